//! Scenario parsing and checking: matrix forms, timing, seeds, key-naming errors.

use std::path::PathBuf;

use iorac_sim::scenario::{MatrixSpec, Scenario, ScenarioError, ScenarioFile};

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

fn base() -> (ScenarioFile, PathBuf) {
    let path = data("fixture_body2.toml");
    let text = std::fs::read_to_string(&path).expect("scenario present");
    (toml::from_str(&text).expect("parses"), path)
}

#[allow(clippy::result_large_err)] // one error per check; size irrelevant
fn check(file: ScenarioFile) -> Result<Scenario, ScenarioError> {
    let path = data("fixture_body2.toml");
    Scenario::from_file(file, &path, &data(""))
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
    let (file, _) = base();
    let sc = check(file).expect("valid");
    assert_eq!(sc.nq(), 4);
    assert_eq!(sc.np(), 7);
    assert_eq!(sc.parameter_names[0], "body2.m");
    assert_eq!(sc.control_every, 2);
    assert_eq!(sc.samples, 5001);
    assert_eq!(sc.time_of(2), 0.002);
    assert_eq!(sc.variants.len(), 1);
    assert_eq!(sc.variants[0].name, "iorac");
    assert_eq!(sc.seeds(), (None, None));
}

#[test]
fn bad_values_name_their_key() {
    type Edit = Box<dyn Fn(&mut ScenarioFile)>;
    let cases: Vec<(Edit, &str)> = vec![
        (
            Box::new(|f| f.timing.control_rate_hz = 300.0),
            "timing.control_rate_hz",
        ),
        (
            Box::new(|f| f.timing.duration_s = -1.0),
            "timing.duration_s",
        ),
        (
            Box::new(|f| f.initial.q.pop().map(|_| ()).unwrap_or(())),
            "initial.q",
        ),
        (
            Box::new(|f| f.initial.qdot[3] = f64::INFINITY),
            "initial.qdot[3]",
        ),
        (
            Box::new(|f| f.controller.factorisation = Default::default()),
            "controller.fd_step",
        ),
        (Box::new(|f| f.name = "a b".into()), "name"),
        (
            Box::new(|f| f.controller.k1 = MatrixSpec::Diagonal(vec![1.0; 3])),
            "controller.k1",
        ),
        (
            Box::new(|f| f.controller.gamma_inv = MatrixSpec::Diagonal(vec![1.0; 14])),
            "controller.gamma_inv",
        ),
        (
            Box::new(|f| f.models.controller = "nowhere.toml".into()),
            "models.controller",
        ),
        (Box::new(|f| f.output.csv_stride = 0), "output.csv_stride"),
    ];
    for (edit, key) in cases {
        let (mut file, _) = base();
        edit(&mut file);
        let e = check(file).expect_err(key).to_string();
        println!("{e}");
        assert!(
            e.contains("fixture_body2.toml") && e.contains(key),
            "{key}: {e}"
        );
    }
}

#[test]
fn unknown_bodies_and_frames_are_listed() {
    let (mut file, _) = base();
    let text = toml::to_string(&file.blocks[0]).expect("serialise");
    let bad: iorac_sim::scenario::BlockSection =
        toml::from_str(&text.replace("forearm", "hand")).expect("block parses");
    file.blocks[0] = bad;
    let e = check(file).expect_err("unknown body").to_string();
    assert!(e.contains("no body 'hand'") && e.contains("Link4"), "{e}");
}

#[test]
fn the_seed_overrides_seeded_signals() {
    let (mut file, _) = base();
    file.reference = iorac_sim::signals::catalogue::arm4d_fig2_reference(5);
    file.disturbance = Some(iorac_sim::signals::catalogue::arm4d_fig4_disturbance(6));
    assert_eq!(
        check(file.clone()).expect("valid").seeds(),
        (Some(5), Some(6))
    );
    file.seed = Some(11);
    let sc = check(file).expect("valid");
    assert_eq!(sc.seeds(), (Some(11), Some(12)));
    let other = iorac_sim::signals::catalogue::arm4d_fig2_reference(11)
        .build()
        .expect("signal");
    assert_eq!(sc.reference, other);
}
