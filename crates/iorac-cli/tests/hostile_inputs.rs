//! One regression test per class of hostile input of issue 10, through the built binary:
//! sizes that used to crash (a segmentation fault, capacity-overflow panics, aborted
//! allocations, a stack overflow, endless files), values that used to give wrong verdicts
//! (NaN or negative thresholds, windows beyond the run, absurd spans and strides), invalid
//! physics (absurd masses, degenerate load tetrahedra, a `<robo>` root, overflowing dynamics)
//! and messages in internal terms. Each must end with exit code 1 and one stderr line
//! `error: <file>[, line L]: <key>: ...` naming the key and what is allowed, before anything
//! is simulated (`iorac run --check` loads and checks a scenario without running it). The
//! classes `iorac reproduce --only nosuch` and `--out FILE` are tested in `run_cli.rs`.

use std::path::PathBuf;
use std::process::{Command, Output, Stdio};

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .expect("the repository")
}

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("hostile_inputs")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

fn iorac(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_iorac"))
        .args(args)
        .stdin(Stdio::null())
        .output()
        .expect("the iorac binary runs")
}

/// The repository's scenario `base` with each `(from, to)` replaced once (each `from` must
/// occur) and its model paths made absolute, so that it can be written anywhere.
fn scenario(base: &str, edits: &[(&str, &str)]) -> String {
    let path = repo().join("scenarios").join(format!("{base}.toml"));
    let mut text = std::fs::read_to_string(&path).expect("a scenario of the repository");
    for (from, to) in edits {
        assert!(text.contains(from), "{base}.toml has no '{from}'");
        text = text.replacen(from, to, 1);
    }
    let models = format!("\"{}/models/", repo().display());
    text.replace("\"../models/", &models)
}

/// Asserts exit code 1, nothing on stdout and exactly one stderr line starting with
/// `error: ` that contains every needle and no internal name.
fn expect_error(what: &str, out: &Output, needles: &[&str]) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    println!("{what}: {stderr}");
    assert_eq!(
        out.status.code(),
        Some(1),
        "{what}: {:?}: {stderr}",
        out.status
    );
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 1, "{what}: stderr must be one line: {stderr}");
    assert!(lines[0].starts_with("error: "), "{what}: {stderr}");
    for n in needles {
        assert!(lines[0].contains(n), "{what}: '{n}' missing from: {stderr}");
    }
    for internal in ["::", "VecStorage", "panicked"] {
        assert!(
            !lines[0].contains(internal),
            "{what}: internal term: {stderr}"
        );
    }
    assert!(out.stdout.is_empty(), "{what}: nothing on stdout");
}

/// Writes `text` as `<name>.toml` and checks it with `iorac run --check`: an error with
/// every needle.
fn expect_scenario_error(name: &str, text: &str, needles: &[&str]) {
    let dir = scratch(name);
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).expect("write the scenario");
    let out = iorac(&["run", "--check", &path.display().to_string()]);
    expect_error(name, &out, needles);
}

fn arm3() -> String {
    repo()
        .join("crates/iorac-cli/tests/data/arm3.urdf")
        .display()
        .to_string()
}

fn states() -> String {
    repo()
        .join("crates/iorac-cli/tests/data/states.json")
        .display()
        .to_string()
}

const TWO_TO_62: &str = "4611686018427387904";

#[test]
fn run_check_validates_every_scenario_without_simulating() {
    let dir = scratch("check");
    for name in ["fig2", "fig4", "fig6e", "fig6f"] {
        let path = dir.join(format!("{name}.toml"));
        std::fs::write(&path, scenario(name, &[])).expect("write");
        let out = iorac(&["run", "--check", &path.display().to_string()]);
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(stdout.contains(": valid ("), "{stdout}");
    }
    let entries = std::fs::read_dir(&dir).expect("dir").count();
    assert_eq!(entries, 4, "--check writes nothing");
}

#[test]
fn seeded_dims_of_2_pow_62_are_errors_not_a_segmentation_fault() {
    let noise = format!("base = 5e-4, dims = {TWO_TO_62}");
    expect_scenario_error(
        "noise_dims",
        &scenario("fig6e", &[("base = 5e-4, dims = 3", &noise)]),
        &[
            "line 101",
            "estimator.noise[0].amplitudes.dims",
            "at most 1000 rows",
        ],
    );
    let reference = format!("amplitudes = {{ kind = \"seeded\", base = 0.4, dims = {TWO_TO_62} }}");
    expect_scenario_error(
        "reference_dims",
        &scenario(
            "fig2",
            &[("amplitudes = { kind = \"seeded\", base = 0.4 }", &reference)],
        ),
        &["reference.amplitudes.dims", "at most 1000 rows"],
    );
}

#[test]
fn frequency_counts_of_2_pow_62_and_1e9_are_errors() {
    let n62 = format!("n = {TWO_TO_62}");
    for (name, base, from, key) in [
        ("reference_n", "fig2", "n = 10", "reference.frequencies.n"),
        (
            "disturbance_n",
            "fig4",
            "n = 20",
            "disturbance.frequencies.n",
        ),
        ("bmflc_n", "fig6f", "n = 16", "blocks[2].frequencies.n"),
        ("tremor_n", "fig6e", "n = 7", "user_torque.frequencies.n"),
    ] {
        for n in [n62.as_str(), "n = 1000000000"] {
            expect_scenario_error(
                name,
                &scenario(base, &[(from, n)]),
                &[key, "1 to 1000 are accepted"],
            );
        }
    }
}

#[test]
fn a_run_of_1e6_s_and_a_sim_rate_of_1e7_hz_are_errors() {
    expect_scenario_error(
        "duration",
        &scenario("fig2", &[("duration_s = 300.0", "duration_s = 1e6")]),
        &["timing.duration_s", "5e8 plant steps", "1 to 1e8"],
    );
    expect_scenario_error(
        "sim_rate",
        &scenario(
            "fig2",
            &[
                ("sim_rate_hz = 500.0", "sim_rate_hz = 1e7"),
                ("control_rate_hz = 250.0", "control_rate_hz = 5e6"),
            ],
        ),
        &[
            "line 12",
            "timing.sim_rate_hz",
            "1e7 Hz must lie in (0, 100000] Hz",
        ],
    );
}

#[test]
fn a_urdf_nested_13000_levels_deep_is_refused() {
    let dir = scratch("deep_xml");
    let path = dir.join("deep.urdf");
    let xml = format!(
        "<robot name=\"r\">{}{}<link name=\"a\"/></robot>",
        "<a>".repeat(13_000),
        "</a>".repeat(13_000)
    );
    std::fs::write(&path, xml).expect("write");
    let out = iorac(&[
        "dynamics",
        "--urdf",
        &path.display().to_string(),
        "--states",
        &states(),
    ]);
    expect_error(
        "deep urdf",
        &out,
        &["deep.urdf", "nested more than 100 levels"],
    );
}

#[test]
fn deeply_nested_toml_and_json_are_refused() {
    let dir = scratch("deep_toml_json");
    let deep = format!("{}{}", "[".repeat(100_000), "]".repeat(100_000));
    let model = dir.join("deep_model.toml");
    std::fs::write(&model, format!("gravity = {deep}\n")).expect("write");
    let out = iorac(&[
        "dynamics",
        "--model",
        &model.display().to_string(),
        "--states",
        &states(),
    ]);
    expect_error(
        "deep model",
        &out,
        &["deep_model.toml, line 1", "nested more than 32"],
    );
    let json = dir.join("deep_states.json");
    std::fs::write(&json, &deep).expect("write");
    let out = iorac(&[
        "dynamics",
        "--urdf",
        &arm3(),
        "--states",
        &json.display().to_string(),
    ]);
    expect_error(
        "deep states",
        &out,
        &["deep_states.json, line 1", "nested more than 32"],
    );
    let text = scenario("fig2", &[("seed = 1", &format!("seed = 1\nx = {deep}"))]);
    expect_scenario_error("deep_scenario", &text, &["line 6", "nested more than 32"]);
}

#[cfg(unix)]
#[test]
fn endless_files_are_refused_after_their_size_limit() {
    let zero = "/dev/zero";
    let out = iorac(&["dynamics", "--urdf", zero, "--states", &states()]);
    expect_error("urdf", &out, &["/dev/zero", "larger than 33554432 bytes"]);
    let out = iorac(&["dynamics", "--model", zero, "--states", &states()]);
    expect_error("model", &out, &["/dev/zero", "larger than 8388608 bytes"]);
    let out = iorac(&["dynamics", "--urdf", &arm3(), "--states", zero]);
    expect_error("states", &out, &["/dev/zero", "larger than 67108864 bytes"]);
    let stdin = std::fs::File::open(zero).expect("/dev/zero");
    let out = Command::new(env!("CARGO_BIN_EXE_iorac"))
        .args(["dynamics", "--urdf", &arm3(), "--states", "-"])
        .stdin(stdin)
        .output()
        .expect("runs");
    expect_error("stdin", &out, &["<stdin>", "larger than 67108864 bytes"]);
    let out = iorac(&["run", "--check", zero]);
    expect_error(
        "scenario",
        &out,
        &["/dev/zero", "larger than 8388608 bytes"],
    );
    let text = scenario(
        "fig2",
        &[("\"../models/arm4d/plant.toml\"", "\"/dev/zero\"")],
    );
    expect_scenario_error("plant", &text, &["models.plant", "not a regular file"]);
}

/// Every threshold of every analysis: NaN, negative and infinite values are errors naming
/// the key (a NaN mass tolerance used to make the Fig. 2 mass claim hold).
#[test]
fn nan_negative_or_infinite_thresholds_are_errors() {
    let cases: [(&str, &str, &[&str]); 4] = [
        (
            "fig2",
            "kind = \"arm4d_fig2\"",
            &[
                "mass_tolerance",
                "convergence_ratio",
                "parameter_fraction",
                "settle_after_s",
                "mass_deadline_s",
                "late_window_s",
                "plot_window_s",
            ],
        ),
        (
            "fig3",
            "kind = \"arm4d_fig3\"",
            &[
                "c_phi_tolerance",
                "phi_zz_stall_fraction",
                "singular_value_threshold",
                "tracking_rms_limit_rad",
            ],
        ),
        (
            "fig4",
            "kind = \"arm4d_fig4\"",
            &["chatter_ratio", "error_spread"],
        ),
        (
            "fig6f",
            "kind = \"tawe_fig6\"",
            &[
                "tremor_window_s",
                "converged_rms_rad",
                "residual_limit",
                "ratio_limit",
                "spectrum_max_hz",
            ],
        ),
    ];
    for (base, kind, keys) in cases {
        let text = scenario(base, &[]);
        for key in keys {
            for value in ["nan", "-1.0", "inf"] {
                // the key replaces the file's own value (or is added after kind)
                let kept: String = text
                    .lines()
                    .filter(|l| !l.starts_with(&format!("{key} =")))
                    .map(|l| format!("{l}\n"))
                    .collect();
                let edited = kept.replacen(kind, &format!("{kind}\n{key} = {value}"), 1);
                expect_scenario_error(
                    &format!("{base}_{key}"),
                    &edited,
                    &[&format!("analysis.{key}: ")],
                );
            }
        }
    }
    expect_scenario_error(
        "mass_tolerance_nan",
        &scenario("fig2", &[("mass_tolerance = 0.05", "mass_tolerance = nan")]),
        &[
            "line 53",
            "analysis.mass_tolerance",
            "NaN must lie in (0, 1)",
        ],
    );
    expect_scenario_error(
        "chatter_ratio_negative",
        &scenario("fig4", &[("chatter_ratio = 10.0", "chatter_ratio = -1")]),
        &["analysis.chatter_ratio", "-1 must be finite, > 0"],
    );
}

#[test]
fn windows_and_spans_beyond_the_run_are_errors_not_clipped() {
    let windows = "windows = [[0.0, 60.0], [60.0, 300.0]]";
    expect_scenario_error(
        "metrics_window",
        &scenario(
            "fig2",
            &[(windows, "windows = [[0.0, 60.0], [60.0, 400.0]]")],
        ),
        &["metrics.windows[1]", "<= 300 s (the run)"],
    );
    expect_scenario_error(
        "sample_time",
        &scenario("fig2", &[("300.0]\n", "300.5]\n")]),
        &[
            "metrics.sample_times_s[4]",
            "must lie in the run [0, 300] s",
        ],
    );
    for (key, value, needle) in [
        (
            "late_window_s",
            "200.0",
            "longer than the second half of the run (150 s)",
        ),
        ("plot_window_s", "301.0", "longer than the run (300 s)"),
        ("mass_deadline_s", "1e300", "<= 300 s (the run)"),
    ] {
        let edit = format!("kind = \"arm4d_fig2\"\n{key} = {value}");
        let text = scenario(
            "fig2",
            &[
                ("mass_deadline_s = 60.0", ""),
                ("kind = \"arm4d_fig2\"", &edit),
            ],
        );
        expect_scenario_error(key, &text, &[&format!("analysis.{key}"), needle]);
    }
    expect_scenario_error(
        "comparison_window",
        &scenario(
            "fig4",
            &[(
                "comparison_windows = [[120.0, 150.0], [120.0, 240.0]]",
                "comparison_windows = [[120.0, 150.0], [120.0, 241.0]]",
            )],
        ),
        &["analysis.comparison_windows[1]", "<= 240 s (the run)"],
    );
    let edit = "role = \"bmflc\"\ntremor_window_s = 121.0";
    expect_scenario_error(
        "tremor_window",
        &scenario("fig6f", &[("role = \"bmflc\"", edit)]),
        &["analysis.tremor_window_s", "longer than the run (120 s)"],
    );
    expect_scenario_error(
        "regressor_every",
        &scenario(
            "fig3",
            &[("regressor_every_s = 0.1", "regressor_every_s = 700.0")],
        ),
        &["output.regressor_every_s", "[0.004, 600] s"],
    );
    expect_scenario_error(
        "one_snapshot",
        &scenario(
            "fig3",
            &[("regressor_every_s = 0.1", "regressor_every_s = 400.0")],
        ),
        &[
            "output.regressor_every_s",
            "keeps 1 J_p snapshot(s)",
            "at least two",
        ],
    );
}

#[test]
fn a_warmup_of_1e300_s_and_a_huge_noise_offset_are_errors() {
    expect_scenario_error(
        "warmup",
        &scenario("fig6e", &[("duration_s = 30.0", "duration_s = 1e300")]),
        &["warmup.duration_s", "1e300 s must lie in [0, 1e7] s"],
    );
    expect_scenario_error(
        "noise_offset",
        &scenario(
            "fig6e",
            &[("noise_time_offset_s = 120.0", "noise_time_offset_s = inf")],
        ),
        &["warmup.noise_time_offset_s", "inf s must lie in [0, 1e7] s"],
    );
}

#[test]
fn a_csv_stride_of_0_is_an_error() {
    expect_scenario_error(
        "csv_stride",
        &scenario("fig6e", &[("csv_stride = 5", "csv_stride = 0")]),
        &["line 118", "output.csv_stride", "is 0"],
    );
}

#[test]
fn a_non_positive_jw_scale_is_an_error() {
    for value in ["0.0", "-0.5", "nan"] {
        let edit = format!("input_jacobian_times = {value}");
        expect_scenario_error(
            "jw_scale",
            &scenario("fig6e", &[("input_jacobian_times = 0.5", &edit)]),
            &[
                "controller.jw.input_jacobian_times",
                "must lie in (0, 1e12]",
            ],
        );
    }
}

#[test]
fn a_zero_geometry_tolerance_is_an_error() {
    for value in ["0.0", "-1e-6"] {
        let edit = format!("geometry_tolerance = {value}");
        expect_scenario_error(
            "geometry_tolerance",
            &scenario("fig6e", &[("geometry_tolerance = 1e-6", &edit)]),
            &["estimator.geometry_tolerance", "must lie in (0, 1e12]"],
        );
    }
}

#[test]
fn a_link_mass_of_1e300_kg_is_an_error() {
    let dir = scratch("mass");
    let urdf = std::fs::read_to_string(arm3()).expect("arm3");
    let path = dir.join("heavy.urdf");
    std::fs::write(
        &path,
        urdf.replacen("<mass value=\"2.5\"/>", "<mass value=\"1e300\"/>", 1),
    )
    .expect("write");
    let out = iorac(&[
        "dynamics",
        "--urdf",
        &path.display().to_string(),
        "--states",
        &states(),
    ]);
    expect_error(
        "urdf mass",
        &out,
        &[
            "heavy.urdf",
            "link 'link1' (line 8)",
            "1e300",
            "up to 1e6 kg",
        ],
    );
    let plant = std::fs::read_to_string(repo().join("models/arm4d/plant.toml")).expect("plant");
    let path = dir.join("heavy.toml");
    std::fs::write(&path, plant.replacen("mass = 19.64325", "mass = 1e300", 1)).expect("write");
    let out = iorac(&[
        "dynamics",
        "--model",
        &path.display().to_string(),
        "--states",
        "-",
    ]);
    expect_error(
        "model mass",
        &out,
        &["heavy.toml", "bodies[0] 'Link1'", "1e300 kg", "1e6 kg"],
    );
    let text = scenario("fig2", &[]).replacen(
        &format!("{}/models/arm4d/plant.toml", repo().display()),
        &path.display().to_string(),
        1,
    );
    expect_scenario_error("scenario_mass", &text, &["models.plant", "1e300 kg"]);
    // lengths and inertias are bounded too
    let far = urdf.replacen(
        "<origin xyz=\"0.02 -0.01 0.15\"",
        "<origin xyz=\"1e300 0 0\"",
        1,
    );
    let path = dir.join("far.urdf");
    std::fs::write(&path, far).expect("write");
    let out = iorac(&[
        "dynamics",
        "--urdf",
        &path.display().to_string(),
        "--states",
        &states(),
    ]);
    expect_error("urdf length", &out, &["far.urdf", "1e300 m", "up to 1e3 m"]);
}

#[test]
fn coincident_or_coplanar_load_tetrahedra_are_errors() {
    let tetra4 = "xyz = [0.007676, 0.327478, 0.0]";
    let cases = [
        ("coplanar", "xyz = [0.007676, -0.0058553333333333235, 0.0]"),
        (
            "coincident",
            "xyz = [0.21180014523193147, -0.0058553333333333235, -0.11785113019775792]",
        ),
    ];
    for (name, moved) in cases {
        let dir = scratch(&format!("tetra_{name}"));
        let controller = std::fs::read_to_string(repo().join("models/arm4d/controller_body2.toml"))
            .expect("controller model");
        assert!(controller.contains(tetra4));
        let mut edited = controller.replacen(tetra4, moved, 1);
        if name == "coincident" {
            for from in [
                "xyz = [-0.1964481452319315, -0.0058553333333333235, -0.11785113019775792]",
                "xyz = [0.007676, -0.0058553333333333235, 0.23570226039551584]",
            ] {
                edited = edited.replacen(from, moved, 1);
            }
        }
        let path = dir.join("controller.toml");
        std::fs::write(&path, edited).expect("write");
        let text = scenario("fig2", &[]).replacen(
            &format!("{}/models/arm4d/controller_body2.toml", repo().display()),
            &path.display().to_string(),
            1,
        );
        expect_scenario_error(
            name,
            &text,
            &[
                "line 25",
                "blocks[0].vertices",
                "Link4Tetra1",
                "degenerate",
                "Eq. 21",
            ],
        );
    }
}

#[test]
fn a_robo_root_is_not_a_robot() {
    let dir = scratch("robo");
    let urdf = std::fs::read_to_string(arm3()).expect("arm3");
    let path = dir.join("robo.urdf");
    std::fs::write(
        &path,
        urdf.replace("<robot ", "<robo ")
            .replace("</robot>", "</robo>"),
    )
    .expect("write");
    let out = iorac(&[
        "dynamics",
        "--urdf",
        &path.display().to_string(),
        "--states",
        &states(),
    ]);
    expect_error(
        "robo",
        &out,
        &["robo.urdf", "root element is <robo> (line 5)", "<robot>"],
    );
}

#[test]
fn overflowing_dynamics_are_errors_naming_the_state_not_null() {
    let dir = scratch("overflow");
    let path = dir.join("fast.json");
    std::fs::write(
        &path,
        r#"[{"q": [0, 0, 0], "qdot": [0, 0, 0]}, {"q": [0.1, 0.2, 0.3], "qdot": [1e200, 0, 0]}]"#,
    )
    .expect("write");
    let out = iorac(&[
        "dynamics",
        "--urdf",
        &arm3(),
        "--states",
        &path.display().to_string(),
    ]);
    expect_error(
        "qdot 1e200",
        &out,
        &[
            "fast.json: state 1: ",
            "is not finite (inf)",
            "|qdot| = 1e200",
        ],
    );
    // the number of states is bounded by the size of their results
    let many = vec![r#"{"q": [0, 0, 0], "qdot": [0, 0, 0]}"#; 100_000].join(",");
    std::fs::write(&path, format!("[{many}]")).expect("write");
    let out = iorac(&[
        "dynamics",
        "--urdf",
        &arm3(),
        "--states",
        &path.display().to_string(),
    ]);
    expect_error(
        "100000 states",
        &out,
        &[
            "fast.json: 100000 states",
            "at most 20000000 numbers",
            "split",
        ],
    );
    // a huge but harmless state stays a result
    std::fs::write(&path, r#"[{"q": [1e10, 0, 0], "qdot": [1, 0, 0]}]"#).expect("write");
    let out = iorac(&[
        "dynamics",
        "--urdf",
        &arm3(),
        "--states",
        &path.display().to_string(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    let states = &stdout[stdout.find("\"states\"").expect("states")..];
    assert!(!states.contains("null"), "{states}");
}

#[test]
fn messages_use_the_users_terms() {
    // the switching gain used to be printed as a `VecStorage { .. }` dump
    expect_scenario_error(
        "switching_gain",
        &scenario(
            "fig4",
            &[("switching_gain = [", "switching_gain = [-1.0, ")],
        ),
        &["feedback[0].switching_gain[0]", "-1 must lie in [0, 1e12]"],
    );
    // a value of the wrong type is named by its key, not only its line
    expect_scenario_error(
        "seed_negative",
        &scenario("fig2", &[("seed = 1", "seed = -1")]),
        &["line 5: seed: invalid value: integer `-1`"],
    );
    expect_scenario_error(
        "q_string",
        &scenario("fig2", &[("q = [", "q = [\"a\", ")]),
        &["initial.q[0]: invalid type: string \"a\", expected f64"],
    );
    let dir = scratch("model_type");
    let plant = std::fs::read_to_string(repo().join("models/arm4d/plant.toml")).expect("plant");
    let path = dir.join("typed.toml");
    std::fs::write(&path, plant.replacen("mass = 19.64325", "mass = \"x\"", 1)).expect("write");
    let out = iorac(&[
        "dynamics",
        "--model",
        &path.display().to_string(),
        "--states",
        "-",
    ]);
    expect_error(
        "model type",
        &out,
        &[
            "typed.toml, line",
            "bodies[0].mass: invalid type: string \"x\"",
        ],
    );
    // infinity is `inf`, not NaN
    expect_scenario_error(
        "k1_inf",
        &scenario("fig2", &[("k1 = 4.0", "k1 = inf")]),
        &["controller.k1", "inf must be a finite number"],
    );
    // signal errors name the key, not `MultiSine::...`
    expect_scenario_error(
        "amplitude_base",
        &scenario("fig2", &[("base = 0.4", "base = -0.4")]),
        &["reference.amplitudes.base", "-0.4 must lie in [0, 1e12]"],
    );
    expect_scenario_error(
        "frequency",
        &scenario("fig2", &[("lo_hz = 0.2", "lo_hz = -0.2")]),
        &[
            "reference.frequencies.lo_hz",
            "-0.2 Hz must lie in [0, 250) Hz",
        ],
    );
    expect_scenario_error(
        "explicit_row",
        &scenario(
            "fig2",
            &[(
                "amplitudes = { kind = \"seeded\", base = 0.4 }",
                "amplitudes = { kind = \"explicit\", sine = [[0.1]], cosine = [[0.1]] }",
            )],
        ),
        &[
            "reference.amplitudes.sine[0]",
            "has 1 entries; expected 10 (one per frequency)",
        ],
    );
}

/// The safety keys: supervisor limits, adaptation rates and sensor-fault windows are
/// checked at load time like every other number.
#[test]
fn supervisor_adaptation_and_sensor_fault_values_are_checked() {
    let torque = "torque_limit = [160.0, 60.0, 20.0, 25.0]";
    let rate = "torque_rate_limit = 4000.0";
    for (name, from, to, needles) in [
        (
            "torque_limit_nan",
            torque,
            "torque_limit = [160.0, nan, 20.0, 25.0]",
            &["supervisor.torque_limit[1]", "NaN must lie in (0, 1e12]"][..],
        ),
        (
            "torque_limit_zero",
            torque,
            "torque_limit = [160.0, 60.0, 0.0, 25.0]",
            &["line 71", "supervisor.torque_limit[2]", "(0, 1e12]"],
        ),
        (
            "rate_limit_huge",
            rate,
            "torque_rate_limit = 1e300",
            &[
                "supervisor.torque_rate_limit",
                "1e300 must lie in (0, 1e12]",
            ],
        ),
        (
            "velocity_limit_negative",
            rate,
            "torque_rate_limit = 4000.0\nvelocity_limit = -1.0",
            &["supervisor.velocity_limit", "-1 must lie in (0, 1e12]"],
        ),
        (
            "soft_margin_negative",
            rate,
            "torque_rate_limit = 4000.0\nsoft_margin = -0.1",
            &["supervisor.soft_margin", "-0.1 must lie in [0, 1e12]"],
        ),
        (
            "measurement_age",
            rate,
            "torque_rate_limit = 4000.0\nmax_measurement_age_s = inf",
            &[
                "supervisor.max_measurement_age_s",
                "inf s must lie in (0, 1e7] s",
            ],
        ),
        (
            "joint_range",
            "[output]",
            "[[supervisor.joints]]\nmotor = \"q1\"\nlower = 1.0\nupper = -1.0\n\n[output]",
            &["supervisor.joints[0].upper", "must be above lower = 1"],
        ),
        (
            "sigma_negative",
            "sigma = 1e-3 }",
            "sigma = -1e-3 }",
            &[
                "feedback[2].adaptation.leakage.sigma",
                "-0.001 must lie in (0, 1e12]",
            ],
        ),
        (
            "minimum_mass_nan",
            "set = { minimum_mass = 0.01 }",
            "set = { minimum_mass = nan }",
            &["blocks[0].set.minimum_mass", "NaN must lie in [0, 1e12]"],
        ),
        (
            "fault_beyond_the_run",
            "[output]",
            "[[sensor_faults]]\nkind = \"frozen\"\nstart_s = 3500.0\nend_s = 3700.0\n\n[output]",
            &[
                "sensor_faults[0].end_s",
                "3700 s must lie in (3500, 3600] s",
            ],
        ),
        (
            "fault_start_nan",
            "[output]",
            "[[sensor_faults]]\nkind = \"frozen\"\nstart_s = nan\nend_s = 3.0\n\n[output]",
            &[
                "sensor_faults[0].start_s",
                "NaN s must lie in the run [0, 3600) s",
            ],
        ),
        (
            "long_run_window",
            "window_s = 600.0",
            "window_s = 1e-3",
            &["analysis.window_s", "into 3.6e6 windows; at most 1000"],
        ),
        (
            "growth_limit",
            "rms_growth_limit = 1.05",
            "rms_growth_limit = nan",
            &["analysis.rms_growth_limit", "NaN must be finite, >= 1"],
        ),
    ] {
        expect_scenario_error(name, &scenario("long_run", &[(from, to)]), needles);
    }
}

/// A robot of more than 1000 bodies is refused before its kernels are sized (its M(q) has
/// a million entries; a 100,000-link chain used to be imported body by body).
#[test]
fn robots_of_more_than_1000_bodies_are_errors() {
    let dir = scratch("many_bodies");
    let mut urdf =
        String::from("<?xml version=\"1.0\"?>\n<robot name=\"long\">\n<link name=\"l0\"/>\n");
    let mut model = String::new();
    for i in 1..=1001 {
        urdf.push_str(&format!(
            "<link name=\"l{i}\"/>\n<joint name=\"j{i}\" type=\"revolute\"><parent link=\"l{}\"/><child link=\"l{i}\"/></joint>\n",
            i - 1
        ));
        let parent = if i == 1 {
            String::new()
        } else {
            format!("parent = \"b{}\"\n", i - 1)
        };
        model.push_str(&format!(
            "[[bodies]]\nname = \"b{i}\"\n{parent}type = \"revolute\"\naxis = [0.0, 0.0, 1.0]\nxyz = [0.0, 0.0, 0.1]\nmass = 1.0\ncom = [0.0, 0.0, 0.0]\ninertia = [0.01, 0.0, 0.0, 0.01, 0.0, 0.01]\n\n"
        ));
    }
    urdf.push_str("</robot>\n");
    let path = dir.join("long.urdf");
    std::fs::write(&path, urdf).expect("write");
    let out = iorac(&[
        "dynamics",
        "--urdf",
        &path.display().to_string(),
        "--states",
        &states(),
    ]);
    expect_error(
        "1001 links",
        &out,
        &[
            "long.urdf",
            "1002 links (link 'l1001'",
            "at most 1000 links",
        ],
    );
    let path = dir.join("long.toml");
    std::fs::write(&path, model).expect("write");
    let out = iorac(&[
        "dynamics",
        "--model",
        &path.display().to_string(),
        "--states",
        "-",
    ]);
    expect_error("1001 bodies", &out, &["long.toml", "b1001", "at most 1000"]);
}
