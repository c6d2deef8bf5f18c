//! Scenario parsing and compiling: matrix forms, timing, seeds, and errors that name the
//! file, the line and the key.

use std::path::PathBuf;

use iorac_sim::scenario::file::{AmplitudeSpec, SignalSection};
use iorac_sim::scenario::{
    compile, parse, MatrixSpec, RunDescription, ScenarioError, ScenarioFile,
};
use iorac_sim::signals::FrequencyConfig;

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

fn text() -> String {
    std::fs::read_to_string(data("fixture_body2.toml")).expect("scenario present")
}

fn base() -> ScenarioFile {
    parse(&text(), "fixture_body2.toml").expect("parses")
}

#[allow(clippy::result_large_err)] // one error per check; size irrelevant
fn check(file: ScenarioFile) -> Result<RunDescription, ScenarioError> {
    compile(file, &data("fixture_body2.toml"), &text(), None)
}

#[derive(serde::Deserialize)]
struct M {
    m: MatrixSpec,
}

fn matrix(text: &str) -> Result<MatrixSpec, String> {
    toml::from_str::<M>(text)
        .map(|x| x.m)
        .map_err(|e| e.to_string())
}

#[test]
fn matrices_are_scalars_diagonals_or_rows() {
    let s = matrix("m = 2.5").expect("scalar");
    assert_eq!(
        s.to_matrix(3).expect("3x3"),
        nalgebra::DMatrix::identity(3, 3) * 2.5
    );
    let d = matrix("m = [1.0, 2.0]").expect("diag");
    assert_eq!(d.to_matrix(2).expect("2x2")[(1, 1)], 2.0);
    assert!(d
        .to_matrix(3)
        .unwrap_err()
        .contains("2 entries, expected 3"));
    let f = matrix("m = [[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]]").expect("rows");
    let fm = f.to_matrix(2).expect("3x2");
    assert_eq!((fm.nrows(), fm.ncols(), fm[(2, 0)]), (3, 2, 5.0));
    assert!(f.to_matrix(3).unwrap_err().contains("row 0 has 2 entries"));
    assert!(matrix("m = [1.0, [2.0]]")
        .unwrap_err()
        .contains("not a mix"));
    assert!(matrix("m = \"x\"").is_err());
    assert!(matrix("m = [nan]")
        .expect("parses")
        .to_matrix(1)
        .unwrap_err()
        .contains("finite"));
    assert_eq!(
        matrix("m = 3").expect("integer").to_matrix(1).expect("1x1")[(0, 0)],
        3.0
    );
}

#[test]
fn the_fixture_scenario_resolves_blocks_and_timing() {
    let d = check(base()).expect("valid");
    assert_eq!(d.plant.nq(), 4);
    assert_eq!(d.controller.np(), 7);
    assert_eq!(d.controller.parameter_names[0], "body2.m");
    assert_eq!(d.timing.control_every, 2);
    assert_eq!(d.timing.samples, 5001);
    assert_eq!(d.timing.time_of(2), 0.002);
    assert_eq!(d.controller.variants.len(), 1);
    assert_eq!(d.controller.variants[0].name, "iorac");
    assert_eq!(d.signals.seeds, vec![("reference".to_string(), None)]);
    assert_eq!(d.controlled_names(), ["q1", "q2", "q3", "q4"]);
}

#[test]
fn bad_values_name_their_file_line_and_key() {
    type Edit = Box<dyn Fn(&mut ScenarioFile)>;
    let cases: Vec<(Edit, &str, Option<usize>)> = vec![
        (
            Box::new(|f| f.timing.control_rate_hz = 300.0),
            "timing.control_rate_hz",
            Some(14),
        ),
        (
            Box::new(|f| f.timing.duration_s = -1.0),
            "timing.duration_s",
            Some(15),
        ),
        (
            Box::new(|f| {
                f.initial.q.as_mut().map(|q| q.pop());
            }),
            "initial.q",
            Some(18),
        ),
        (
            Box::new(|f| {
                if let Some(q) = f.initial.qdot.as_mut() {
                    q[3] = f64::INFINITY;
                }
            }),
            "initial.qdot[3]",
            Some(19),
        ),
        (
            Box::new(|f| f.controller.factorisation = Default::default()),
            "controller.fd_step",
            None,
        ),
        (Box::new(|f| f.name = "a b".into()), "name", Some(5)),
        (
            Box::new(|f| f.controller.k1 = MatrixSpec::Diagonal(vec![1.0; 3])),
            "controller.k1",
            None,
        ),
        (
            Box::new(|f| f.controller.gamma_inv = Some(MatrixSpec::Diagonal(vec![1.0; 14]))),
            "controller.gamma_inv",
            None,
        ),
        (
            Box::new(|f| f.models.controller = Some("nowhere.toml".into())),
            "models.controller",
            None,
        ),
        (
            Box::new(|f| f.output.csv_stride = 0),
            "output.csv_stride",
            None,
        ),
        (
            Box::new(|f| f.metrics.windows = Some(vec![[0.0, 11.0]])),
            "metrics.windows[0]",
            None,
        ),
        (
            Box::new(|f| f.metrics.chatter_cutoff_hz = Some(f64::NAN)),
            "metrics.chatter_cutoff_hz",
            None,
        ),
    ];
    for (edit, key, line) in cases {
        let mut file = base();
        edit(&mut file);
        let e = check(file).expect_err(key).to_string();
        println!("{e}");
        assert!(
            e.contains("fixture_body2.toml") && e.contains(key),
            "{key}: {e}"
        );
        if let Some(line) = line {
            assert!(e.contains(&format!("line {line}:")), "{key}: {e}");
        }
    }
}

#[test]
fn unknown_bodies_and_frames_are_listed() {
    let mut file = base();
    file.blocks[0].body = Some("hand".into());
    let e = check(file).expect_err("unknown body").to_string();
    assert!(e.contains("no body 'hand'") && e.contains("Link4"), "{e}");
}

#[test]
fn an_unknown_key_is_a_parse_error_with_its_line() {
    let bad = text().replace("c1 = 4.0", "c1 = 4.0\nc7 = 1.0");
    let e = parse(&bad, "fixture_body2.toml")
        .expect_err("unknown key")
        .to_string();
    assert!(
        e.contains("fixture_body2.toml, line") && e.contains("c7"),
        "{e}"
    );
}

fn seeded(seed: Option<u64>, offset: Option<u64>) -> SignalSection {
    SignalSection {
        frequencies: FrequencyConfig::Linspace {
            lo_hz: 0.2,
            hi_hz: 0.4,
            n: 10,
        },
        amplitudes: AmplitudeSpec::Seeded {
            base: 0.4,
            dims: None,
            seed,
        },
        seed_offset: offset,
        scale: None,
        offset: None,
    }
}

#[test]
fn signals_draw_from_the_scenario_seed_plus_their_offset() {
    let mut file = base();
    file.reference = seeded(None, None);
    file.disturbance = Some(seeded(None, Some(1)));
    let d = check(file.clone()).expect("valid");
    assert_eq!(
        d.signals.seeds,
        vec![
            ("reference".to_string(), Some(1)),
            ("disturbance".to_string(), Some(2))
        ]
    );
    file.seed = Some(11);
    let d = check(file.clone()).expect("valid");
    assert_eq!(d.signals.seeds[1], ("disturbance".to_string(), Some(12)));
    // --seed replaces the file's seed; a pinned seed stays.
    file.reference = seeded(Some(5), None);
    let d = compile(file, &data("fixture_body2.toml"), &text(), Some(20)).expect("valid");
    assert_eq!(d.signals.seeds[0], ("reference".to_string(), Some(5)));
    assert_eq!(d.signals.seeds[1], ("disturbance".to_string(), Some(21)));
}
