//! A closed-chain scenario (the wrist exoskeleton, fig6abc) with an explicit reference given
//! as amplitudes per harmonic runs, and the recorded reference equals the formula
//! `r_j(t) = σ_j Σ_k (A_jk sin(2π f_k t) + B_jk cos(2π f_k t)) + o_j` at every sample.

use std::path::PathBuf;

use iorac_sim::runner::run_all;
use iorac_sim::scenario::{compile, parse};
use iorac_sim::warmup::WarmupCache;

#[test]
fn an_explicit_reference_on_a_closed_chain_is_recorded_as_its_formula() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/fig6abc.toml");
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("duration_s = 60.0", "duration_s = 2.0")
        .replace("windows = [[0.0, 10.0], [10.0, 60.0]]", "windows = [[0.0, 2.0]]")
        .replace(
            "amplitudes = { kind = \"seeded\", base = 0.4 }",
            "amplitudes = { kind = \"explicit\", sine = [[0.1, -0.05], [0.2, 0.0]], cosine = [[0.0, 0.03], [-0.1, 0.04]] }\noffset = [0.01, -0.02]",
        )
        .replace(
            "frequencies = { kind = \"linspace\", lo_hz = 0.2, hi_hz = 0.4, n = 10 }",
            "frequencies = { kind = \"list\", hz = [0.25, 0.7] }",
        );
    let file = parse(&text, "explicit.toml").unwrap();
    let d = compile(file, &path, &text, None).unwrap();
    assert_eq!(d.signals.seeds, vec![("reference".to_string(), None)]);
    let runs = run_all(&d, 1, &WarmupCache::new(), &|_, _, _| {}).unwrap();
    let rec = &runs[0].recorder;
    let t = rec.column("t").unwrap();
    let (sine, cosine) = ([[0.1, -0.05], [0.2, 0.0]], [[0.0, 0.03], [-0.1, 0.04]]);
    let (scale, offset, f) = ([0.5, 1.0], [0.01, -0.02], [0.25, 0.7]);
    let mut worst: f64 = 0.0;
    for (j, name) in ["r.rud", "r.fe"].iter().enumerate() {
        let r = rec.column(name).unwrap();
        for (k, &tk) in t.iter().enumerate() {
            let s: f64 = (0..2)
                .map(|i| {
                    let w = 2.0 * std::f64::consts::PI * f[i];
                    sine[j][i] * (w * tk).sin() + cosine[j][i] * (w * tk).cos()
                })
                .sum();
            worst = worst.max((r[k] - (scale[j] * s + offset[j])).abs());
        }
    }
    println!("max |r - formula| = {worst:e}");
    assert!(worst < 1e-15, "{worst:e}");
    // and the controller tracked it
    let q = rec.column("q.rud").unwrap();
    let r = rec.column("r.rud").unwrap();
    let last = q.len() - 1;
    assert!((q[last] - r[last]).abs() < 0.05);
}
