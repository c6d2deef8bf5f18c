//! Closed-loop runs of the wrist exoskeleton (paper Fig. 6, docs/experiments.md) on the
//! scenario files of the repository: the known-kinematics tracking converges, 120 s runs keep
//! the chain closed, the filter identifies the wrist, tremor raises the tremor-band error and
//! the time-correct BMFLC lowers it (strongly with a grid that holds every tremor line), the
//! overview's claims hold and can fail, and the runs are deterministic (also with a shared
//! warm-up).

use std::path::PathBuf;

use iorac_paper::tawe::fig6::{self, Merit, Settings};
use iorac_paper::tawe::overview::{overview, Entry};
use iorac_paper::{compile as compile_analysis, Analysis};
use iorac_sim::runner::run_all;
use iorac_sim::scenario::{compile, load, parse, RunDescription};
use iorac_sim::warmup::WarmupCache;

fn path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios")
        .join(format!("{name}.toml"))
}

fn settings(d: &RunDescription) -> Settings {
    match compile_analysis(d).unwrap() {
        Some(Analysis::TaweFig6(s)) => s,
        other => panic!("not a Fig. 6 scenario: {other:?}"),
    }
}

fn measure(name: &str, cache: &WarmupCache) -> (Merit, Settings) {
    let d = load(&path(name), None).unwrap();
    let runs = run_all(&d, 1, cache, &|_, _, _| {}).unwrap();
    let s = settings(&d);
    (fig6::measure(&d, &runs, &s).unwrap(), s)
}

#[test]
fn known_kinematics_tracking_converges_below_5_mrad() {
    let (m, s) = measure("fig6abc", &WarmupCache::new());
    let late = m.run.tracking.last().unwrap();
    assert_eq!(late.window_s, [10.0, 60.0]);
    let residual = m.run.residual.as_ref().unwrap();
    println!(
        "fig6abc RMS eps on [10, 60] s: {:?} rad; on [0, 10] s: {:?}; max residual {:.2e}",
        late.rms_rad, m.run.tracking[0].rms_rad, residual.max
    );
    for j in 0..2 {
        assert!(late.rms_rad[j] < 5e-3, "joint {j}: {}", late.rms_rad[j]);
        assert!(late.rms_rad[j] < m.run.tracking[0].rms_rad[j]);
    }
    assert!(residual.max < 1e-6);
    // without tremor the wrist damping estimates settle near the plant's 0.1
    for d in m
        .damping
        .iter()
        .filter(|d| d.name == "damping.rud" || d.name == "damping.fe")
    {
        assert_eq!(d.truth, Some(0.1));
        assert!((d.last - 0.1).abs() < 0.05, "{}: {}", d.name, d.last);
    }
    assert!(fig6::claims(&m, &s).iter().all(|c| c.holds));
    // A demanding criterion fails: the claim can come out "does not hold".
    let strict = Settings {
        converged_rms_rad: 1e-4,
        ..s
    };
    let c = fig6::claims(&m, &strict);
    assert!(
        !c.iter()
            .find(|c| c.id.ends_with("errors_converge"))
            .unwrap()
            .holds
    );
}

#[test]
fn wki_runs_keep_the_chain_closed_and_the_bmflc_suppresses_tremor() {
    let cache = WarmupCache::new();
    let runs: Vec<(Merit, Settings)> = ["fig6d", "fig6e", "fig6f", "fig6f_grid11"]
        .iter()
        .map(|n| measure(n, &cache))
        .collect();
    let q = runs[0]
        .0
        .run
        .estimator
        .as_ref()
        .unwrap()
        .after_warmup
        .unwrap();
    println!("identification after the warm-up: {q:?}");
    assert!(q.d0_error_mm < 0.5 && q.d1_error_mm < 0.5, "{q:?}");
    assert!(q.mu0_angle_error_deg < 1.0, "{q:?}");
    for (m, _) in &runs {
        let r = m.run.residual.as_ref().unwrap();
        assert!(r.max < 1e-6, "{}: {}", m.name, r.max);
        assert_eq!(m.duration_s, 120.0);
    }
    let band = |m: &Merit| m.tremor_band.as_ref().unwrap().final_rms_both_rad;
    let (bd, be, bf, bg) = (
        band(&runs[0].0),
        band(&runs[1].0),
        band(&runs[2].0),
        band(&runs[3].0),
    );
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
    let lines = |m: &Merit| m.tremor_band.as_ref().unwrap().lines.clone();
    for (le, lf) in lines(&runs[1].0).iter().zip(lines(&runs[2].0)) {
        assert!(le.exact_bin && lf.exact_bin);
        if (le.frequency_hz - le.frequency_hz.round()).abs() < 1e-9 {
            for j in 0..2 {
                assert!(lf.amplitude_rad[j] * 10.0 < le.amplitude_rad[j]);
            }
        }
    }
    // The filter keeps identifying during the runs (c_w near the simulated wrist's ~0.5).
    let c_w = runs[0]
        .0
        .run
        .estimator
        .as_ref()
        .unwrap()
        .after_run
        .unwrap()
        .c_w;
    assert!((c_w - 0.5).abs() < 0.1, "c_w = {c_w}");
    // The overview's claims hold, and fail when the tremor run is the no-tremor run.
    let entries: Vec<Entry> = runs
        .iter()
        .map(|(merit, settings)| Entry {
            settings: settings.clone(),
            merit: merit.clone(),
        })
        .collect();
    let section = overview(&entries).unwrap();
    assert_eq!(section.claims.len(), 3);
    assert!(
        section.claims.iter().all(|c| c.holds),
        "{:?}",
        section.claims
    );
    let mut swapped = entries.clone();
    swapped[1].merit = entries[0].merit.clone();
    swapped[0].merit = entries[1].merit.clone();
    let section = overview(&swapped).unwrap();
    assert!(
        !section.claims[0].holds,
        "tremor / no tremor swapped must fail"
    );
}

#[test]
fn runs_are_deterministic_and_a_shared_warmup_changes_nothing() {
    let short = |name: &str| {
        let p = path(name);
        let text = std::fs::read_to_string(&p).unwrap();
        let mut f = parse(&text, name).unwrap();
        f.timing.duration_s = 5.0;
        f.metrics.windows = None;
        f.analysis = None;
        if let Some(w) = &mut f.warmup {
            w.duration_s = 2.0;
        }
        compile(f, &p, &text, None).unwrap()
    };
    let record = |name: &str, cache: &WarmupCache| {
        let d = short(name);
        run_all(&d, 1, cache, &|_, _, _| {}).unwrap().remove(0)
    };
    let (a, b) = (
        record("fig6f", &WarmupCache::new()),
        record("fig6f", &WarmupCache::new()),
    );
    assert_eq!(a.recorder, b.recorder);
    assert_eq!(a.final_estimates, b.final_estimates);
    let shared = WarmupCache::new();
    let c = record("fig6f", &shared);
    let e1 = record("fig6e", &shared);
    let e2 = record("fig6e", &WarmupCache::new());
    assert_eq!(c.recorder, a.recorder);
    assert_eq!(e1.recorder, e2.recorder);
    assert_eq!(e1.quality_after_warmup, e2.quality_after_warmup);
}
