//! Closed-loop TAWE runs (paper Fig. 6, experiments §2) on the scenario files of the
//! repository: the known-kinematics tracking converges, a 120 s run keeps the chain closed,
//! the WKI filter identifies the wrist, tremor raises the tremor-band error and the
//! time-correct BMFLC lowers it (strongly with a grid that holds every tremor line), and the
//! runs are deterministic.

use std::path::PathBuf;

use iorac_sim::tawe::analysis::{summarize, TaweSummary};
use iorac_sim::tawe::run::{
    control_instant, run_after_warmup, run_scenario_cached, warm_up, WarmupCache, WarmupResult,
};
use iorac_sim::tawe::{run_scenario, TaweScenario};

fn scenario(name: &str) -> TaweScenario {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios")
        .join(format!("{name}.toml"));
    TaweScenario::load(&path, None).unwrap()
}

fn run_with(name: &str, warmup: &WarmupResult) -> TaweSummary {
    let mut sc = scenario(name);
    let rec = run_after_warmup(&mut sc, Some(warmup), &mut |_, _| {}).unwrap();
    summarize(&sc, &rec).unwrap()
}

#[test]
fn known_kinematics_tracking_converges_below_5_mrad() {
    let mut sc = scenario("fig6abc");
    let rec = run_scenario(&mut sc, &mut |_, _| {}).unwrap();
    let s = summarize(&sc, &rec).unwrap();
    let late = s.windows.last().unwrap();
    assert_eq!(late.window_s, [10.0, 60.0]);
    println!(
        "fig6abc RMS eps on [10, 60] s: {:.3e}, {:.3e} rad; on [0, 10] s: {:.3e}, {:.3e}; max residual {:.2e}",
        late.rms_rad[0], late.rms_rad[1], s.windows[0].rms_rad[0], s.windows[0].rms_rad[1],
        s.max_constraint_residual
    );
    for j in 0..2 {
        assert!(late.rms_rad[j] < 5e-3, "joint {j}: {}", late.rms_rad[j]);
        // the errors shrink after the start-up transient
        assert!(late.rms_rad[j] < s.windows[0].rms_rad[j]);
    }
    assert!(s.max_constraint_residual < 1e-6);
    // without tremor the wrist damping estimates settle near the true 0.1
    for d in s
        .damping
        .iter()
        .filter(|d| d.name == "damping.rud" || d.name == "damping.fe")
    {
        assert!((d.last - 0.1).abs() < 0.05, "{}: {}", d.name, d.last);
    }
}

#[test]
fn feedback_gain_at_the_zero_pose_matches_the_reference() {
    // experiments §2: c1 R^-1 ≈ [[0.663, 0.050], [0.050, 0.750]] at the zero pose.
    let mut sc = scenario("fig6abc");
    let n = sc.plant.nq();
    let (q0, _) = sc.plant.consistent_state(&[0.0, 0.0], &[0.0, 0.0]).unwrap();
    assert_eq!(q0.len(), n);
    let instant = control_instant(&sc, None, &q0).unwrap();
    let c = instant.controller().controller();
    let g = c.r_inverse() * c.gains().c1;
    let expected = [[0.663, 0.050], [0.050, 0.750]];
    for i in 0..2 {
        for j in 0..2 {
            assert!((g[(i, j)] - expected[i][j]).abs() < 5e-4, "c1 R^-1 = {g}");
        }
    }
}

#[test]
fn wki_runs_keep_the_chain_closed_and_the_bmflc_suppresses_tremor() {
    // One initialisation serves every run (it depends only on the plant, the reference, the
    // noise and the filter settings, which the four scenarios share).
    let mut base = scenario("fig6d");
    let warmup = warm_up(&mut base).unwrap();
    let q = warmup.quality;
    println!("WKI after the initialisation: {q:?}");
    assert!(q.d0_error_mm < 0.5 && q.d1_error_mm < 0.5, "{q:?}");
    assert!(q.mu0_angle_error_deg < 1.0, "{q:?}");
    let d = run_with("fig6d", &warmup);
    let e = run_with("fig6e", &warmup);
    let f = run_with("fig6f", &warmup);
    let g = run_with("fig6f_grid11", &warmup);
    for s in [&d, &e, &f, &g] {
        assert!(
            s.max_constraint_residual < 1e-6,
            "{}: {}",
            s.name,
            s.max_constraint_residual
        );
        assert_eq!(s.duration_s, 120.0);
    }
    let band = |s: &TaweSummary| s.tremor.as_ref().unwrap().final_rms_both_rad;
    let (bd, be, bf, bg) = (band(&d), band(&e), band(&f), band(&g));
    println!(
        "tremor-band RMS (last 40 s): d {bd:.3e}, e {be:.3e}, f {bf:.3e}, grid11 {bg:.3e}; (e)/(d) = {:.3}, (f)/(e) = {:.3}, grid11/(e) = {:.4}",
        be / bd,
        bf / be,
        bg / be
    );
    assert!(be / bd > 1.0);
    assert!(bf / be < 1.0);
    assert!(bg / be < 0.1);
    // The 16-line grid cancels the on-grid tremor lines (3, 4, 5, 6 Hz) by more than 10x.
    let lines = |s: &TaweSummary| s.tremor.as_ref().unwrap().lines.clone();
    for (le, lf) in lines(&e).iter().zip(lines(&f)) {
        assert!(le.exact_bin && lf.exact_bin);
        if (le.frequency_hz - le.frequency_hz.round()).abs() < 1e-9 {
            for j in 0..2 {
                assert!(
                    lf.amplitude_rad[j] * 10.0 < le.amplitude_rad[j],
                    "{} Hz joint {j}: {} vs {}",
                    le.frequency_hz,
                    lf.amplitude_rad[j],
                    le.amplitude_rad[j]
                );
            }
        }
    }
    // The filter keeps identifying during the runs (c_w approaches the simulated wrist's
    // equivalent value of about 0.5).
    let c_w = d.wki_after_run.unwrap().c_w;
    assert!((c_w - 0.5).abs() < 0.1, "c_w = {c_w}");
}

#[test]
fn runs_are_deterministic() {
    let record = || {
        let mut sc = scenario("fig6f");
        sc.samples = 2501; // 5 s
        sc.warmup_samples = 1001; // 2 s
        run_scenario(&mut sc, &mut |_, _| {}).unwrap()
    };
    let (a, b) = (record(), record());
    assert_eq!(a.samples, b.samples);
    assert_eq!(a.estimates, b.estimates);
    assert_eq!(a.final_estimates, b.final_estimates);
    // A shared initialisation gives the same run as a fresh one, also for a second scenario
    // that reuses it.
    let cache = WarmupCache::new();
    let cached = |name: &str| {
        let mut sc = scenario(name);
        sc.samples = 2501;
        sc.warmup_samples = 1001;
        run_scenario_cached(&mut sc, &cache, &mut |_, _| {}).unwrap()
    };
    let c = cached("fig6f");
    assert_eq!(c.samples, a.samples);
    let e1 = cached("fig6e");
    let mut sc = scenario("fig6e");
    sc.samples = 2501;
    sc.warmup_samples = 1001;
    let e2 = run_scenario(&mut sc, &mut |_, _| {}).unwrap();
    assert_eq!(e1.samples, e2.samples);
    assert_eq!(e1.wki_after_warmup, e2.wki_after_warmup);
}
