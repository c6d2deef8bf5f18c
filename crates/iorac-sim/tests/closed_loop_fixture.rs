//! The closed loop against the authors' script (fixture `closed_loop_body2_nodist_iorac.json`,
//! 10 s of the Fig. 2 setting under GNU Octave; docs/models/arm4d.md, fixtures):
//! with the authors' controller form (`factorisation = "reference"`) the runner reproduces
//! q, qdot at every sample and p_hat, the feedback and the commanded torque at every control
//! step to 1e-9; with the skew-consistent Christoffel factorisation the per-joint RMS
//! tracking error stays within 10 % of the reference run's.

use std::path::PathBuf;

use iorac_sim::runner::{run_variant, RunOutput};
use iorac_sim::scenario::file::FactorisationSpec;
use iorac_sim::scenario::{compile, RunDescription, ScenarioFile};
use iorac_sim::warmup::WarmupCache;
use serde_json::Value;

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

fn fixture() -> Value {
    let text = std::fs::read_to_string(data("closed_loop_body2_nodist_iorac.json"))
        .expect("fixture present");
    serde_json::from_str(&text).expect("fixture is JSON")
}

fn numbers(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

fn scenario(factorisation: FactorisationSpec) -> RunDescription {
    let path = data("fixture_body2.toml");
    let text = std::fs::read_to_string(&path).expect("scenario present");
    let mut file: ScenarioFile = toml::from_str(&text).expect("scenario parses");
    file.controller.factorisation = factorisation;
    if factorisation != FactorisationSpec::Reference {
        file.controller.fd_step = None;
    }
    compile(file, &path, &text, None).expect("scenario is valid")
}

fn run(factorisation: FactorisationSpec) -> RunOutput {
    let s = scenario(factorisation);
    run_variant(&s, 0, &WarmupCache::new(), None, &mut |_, _| {}).expect("run completes")
}

fn column(out: &RunOutput, name: &str) -> Vec<f64> {
    out.recorder.column(name).expect("column exists").to_vec()
}

/// Per-joint RMS of eps = q - r over the fixture's control instants (rows ii - 1).
fn rms_tracking(out: &RunOutput, rows: &[usize]) -> [f64; 4] {
    let mut rms = [0.0; 4];
    for (j, r) in rms.iter_mut().enumerate() {
        let q = column(out, &format!("q.q{}", j + 1));
        let rf = column(out, &format!("r.q{}", j + 1));
        let s: f64 = rows.iter().map(|&k| (q[k] - rf[k]).powi(2)).sum();
        *r = (s / rows.len() as f64).sqrt();
    }
    rms
}

#[test]
fn reference_factorisation_reproduces_the_octave_run() {
    let fx = fixture();
    let out = run(FactorisationSpec::Reference);
    let adapted: Vec<usize> = fx["adapted_indices_0based"]
        .as_array()
        .expect("indices")
        .iter()
        .map(|v| v.as_u64().expect("index") as usize)
        .collect();
    assert_eq!(adapted, vec![4, 5, 6, 7, 11, 12, 13]);
    let names = ["m", "phi_xx", "phi_yy", "phi_zz", "c1", "c2", "c3"];
    let p_cols: Vec<Vec<f64>> = names
        .iter()
        .map(|n| column(&out, &format!("p_hat.body2.{n}")))
        .collect();
    let cols = |prefix: &str| -> Vec<Vec<f64>> {
        (1..=4)
            .map(|j| column(&out, &format!("{prefix}.q{j}")))
            .collect()
    };
    let (q, qd, u, ub, t) = (
        cols("q"),
        cols("qdot"),
        cols("u"),
        cols("u_b"),
        column(&out, "t"),
    );

    // every 500 Hz sample
    let sim_x = fx["sim_steps"]["x"].as_array().expect("x");
    assert_eq!(sim_x.len(), out.recorder.len());
    let mut worst_state = 0.0f64;
    for (k, x) in sim_x.iter().enumerate() {
        let x = numbers(x);
        for j in 0..4 {
            worst_state = worst_state
                .max((q[j][k] - x[j]).abs())
                .max((qd[j][k] - x[4 + j]).abs());
        }
    }
    // every control step
    let steps = fx["control_steps"].as_array().expect("control steps");
    assert_eq!(steps.len(), 2500);
    let (mut worst_p, mut worst_u, mut worst_ub, mut worst_t) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for s in steps {
        let ii = s["ii"].as_u64().expect("ii") as usize;
        assert_eq!(ii % 2, 0, "control at even 1-based samples");
        let row = ii - 1;
        worst_t = worst_t.max((t[row] - s["t"].as_f64().expect("t")).abs());
        let (p_used, p_next) = (numbers(&s["phat_used"]), numbers(&s["phat_next"]));
        for (k, &i) in adapted.iter().enumerate() {
            worst_p = worst_p
                .max((p_cols[k][row] - p_used[i]).abs())
                .max((p_cols[k][row + 1] - p_next[i]).abs());
        }
        let (uj, uf) = (numbers(&s["u_joint"]), numbers(&s["u_feedback"]));
        for j in 0..4 {
            worst_u = worst_u.max((u[j][row] - uj[j]).abs());
            worst_ub = worst_ub.max((ub[j][row] - uf[j]).abs());
            // held for the following step too
            assert_eq!(u[j][row + 1], u[j][row]);
        }
    }
    // zero torque during the first step
    for uj in &u {
        assert_eq!(uj[0], 0.0);
    }
    println!(
        "max |diff| over 10 s: q/qdot {worst_state:.3e}, p_hat {worst_p:.3e}, u {worst_u:.3e} N m, u_b {worst_ub:.3e} N m, t {worst_t:.3e} s"
    );
    assert!(worst_t < 1e-12);
    assert!(worst_state < 1e-9, "state differs by {worst_state:e}");
    assert!(worst_p < 1e-9, "p_hat differs by {worst_p:e}");
    assert!(worst_u < 1e-9, "commanded torque differs by {worst_u:e}");
    assert!(worst_ub < 1e-9, "feedback torque differs by {worst_ub:e}");
}

#[test]
fn christoffel_tracking_error_within_ten_percent_of_the_reference_run() {
    let fx = fixture();
    let rows: Vec<usize> = fx["control_steps"]
        .as_array()
        .expect("steps")
        .iter()
        .map(|s| s["ii"].as_u64().expect("ii") as usize - 1)
        .collect();
    let reference = run(FactorisationSpec::Reference);
    let christoffel = run(FactorisationSpec::Christoffel);
    let (a, b) = (
        rms_tracking(&reference, &rows),
        rms_tracking(&christoffel, &rows),
    );
    // The fixture's own tracking error at the control instants (it must equal the reference run's).
    let mut f = [0.0; 4];
    for (j, fj) in f.iter_mut().enumerate() {
        let s: f64 = fx["control_steps"]
            .as_array()
            .expect("steps")
            .iter()
            .map(|s| (numbers(&s["q"])[j] - numbers(&s["r"])[j]).powi(2))
            .sum();
        *fj = (s / rows.len() as f64).sqrt();
    }
    println!("RMS eps per joint (rad) fixture:     {f:.6?}");
    println!("RMS eps per joint (rad) reference:   {a:.6?}");
    println!("RMS eps per joint (rad) christoffel: {b:.6?}");
    for j in 0..4 {
        assert!((a[j] - f[j]).abs() < 1e-9 * f[j].max(1.0));
        let ratio = b[j] / a[j];
        println!("joint {}: christoffel / reference = {ratio:.4}", j + 1);
        assert!(
            (ratio - 1.0).abs() <= 0.10,
            "joint {}: ratio {ratio}",
            j + 1
        );
    }
    // The two controllers are genuinely different (not the same code path).
    let q_ref = reference.recorder.column("q.q1").expect("q1");
    let q_chr = christoffel.recorder.column("q.q1").expect("q1");
    let max_diff = q_ref
        .iter()
        .zip(q_chr.iter())
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    println!("max |q1 difference| between the two controllers: {max_diff:.3e} rad");
    assert!(max_diff > 1e-6);
}
