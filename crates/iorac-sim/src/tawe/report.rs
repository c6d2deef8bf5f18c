//! The outputs of a TAWE scenario (paper Fig. 6, experiments §2): `timeseries.csv` (the
//! per-sample record of [`super::run::RECORD_COLUMNS`], every `output.csv_stride`-th
//! sample), `estimates.csv` (parameter and filter snapshots), the figure (PNG and SVG),
//! `summary.json` (the figures of merit of [`super::analysis`]), the scenario's claims and
//! tables for `REPORT.md`, and the Fig. 6 overview that compares the WKI runs (the
//! tremor-band ratios (e)/(d) and (f)/(e) and the per-frequency amplitudes).
//!
//! The overview recognises the runs by scenario name: `fig6d`, `fig6e`, `fig6f` (the
//! paper's 16-line BMFLC), `fig6f_grid11` (grid linspace(2, 7, 11)) and `fig6f_timeless`
//! (the reference's time-less regressor).

use std::io::{BufWriter, Write};
use std::path::Path;

use serde_json::json;

use super::analysis::{summarize, TaweSummary, JOINTS};
use super::run::{run_scenario_cached, TaweRecord, WarmupCache};
use super::scenario::TaweScenario;
use crate::error::SimError;
use crate::experiments::{num, Analysis, Claim, FigureOut, Table};
use crate::metrics::{amplitude_spectrum, SampledSignal};
use crate::plot::{Figure, Panel};
use crate::recorder::Recorder;
use crate::report::ReportSection;

/// Threshold of the known-kinematics convergence claim: RMS eps on the late window (rad).
pub const CONVERGED_RMS: f64 = 5e-3;
/// Threshold of the constraint-residual claim.
pub const RESIDUAL_LIMIT: f64 = 1e-6;
/// Threshold of the fine-grid BMFLC claim: (f, grid 11) / (e) tremor-band RMS.
pub const FINE_GRID_RATIO: f64 = 0.1;

fn io(path: &Path, e: impl std::fmt::Display) -> SimError {
    SimError::Io {
        path: path.to_path_buf(),
        source: std::io::Error::other(e.to_string()),
    }
}

fn write_csv(recorder: &Recorder, stride: usize, path: &Path) -> Result<(), SimError> {
    let file = std::fs::File::create(path).map_err(|source| SimError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let mut w = BufWriter::with_capacity(1 << 20, file);
    let write = |w: &mut BufWriter<std::fs::File>| -> std::io::Result<()> {
        writeln!(w, "{}", recorder.column_names().join(","))?;
        let columns: Vec<&[f64]> = (0..recorder.column_count())
            .filter_map(|c| recorder.column_at(c))
            .collect();
        for k in (0..recorder.len()).step_by(stride.max(1)) {
            for (c, col) in columns.iter().enumerate() {
                if c > 0 {
                    w.write_all(b",")?;
                }
                write!(w, "{:?}", col[k])?;
            }
            w.write_all(b"\n")?;
        }
        w.flush()
    };
    write(&mut w).map_err(|source| SimError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// The figure of a scenario: Fig. 6 (a)-(c) for known kinematics (angles and errors), or
/// one of Fig. 6 (d)-(f) (errors) with the error spectrum and the damping estimates.
pub fn figure(sc: &TaweScenario, record: &TaweRecord) -> Result<Figure, SimError> {
    let s = &record.samples;
    let t = s.column("t")?;
    let name = &sc.file.name;
    let desc = sc.file.description.clone().unwrap_or_default();
    let duration = sc.file.timing.duration_s;
    if sc.kinematics == super::control::Kinematics::Known {
        let mut fig = Figure::new(3, 1)?.with_title(format!("{name}: {desc}"));
        for (j, label) in ["RUD", "FE"].iter().enumerate() {
            let joint = JOINTS[j];
            fig.add_panel(
                Panel::new(format!("({}) θ_{label} and r_{label}", ["a", "b"][j]))
                    .with_x_label("t (s)")
                    .with_y_label("rad")
                    .with_x_range(0.0, duration)
                    .with_y_range(-1.1, 1.1)
                    .with_line(
                        format!("θ_{label}"),
                        t,
                        s.column(&format!("theta_{joint}"))?,
                    )?
                    .with_dashed_line(format!("r_{label}"), t, s.column(&format!("r_{joint}"))?)?,
            )?;
        }
        fig.add_panel(
            Panel::new("(c) tracking errors ε = θ - r")
                .with_x_label("t (s)")
                .with_y_label("rad")
                .with_x_range(0.0, duration)
                .with_y_range(-0.05, 0.05)
                .with_line("ε_RUD", t, s.column("eps_rud")?)?
                .with_line("ε_FE", t, s.column("eps_fe")?)?,
        )?;
        return Ok(fig);
    }
    let mut fig = Figure::new(3, 1)?.with_title(format!("{name}: {desc}"));
    fig.add_panel(
        Panel::new("tracking errors ε = θ - r (true wrist angles)")
            .with_x_label("t (s)")
            .with_y_label("rad")
            .with_x_range(0.0, duration)
            .with_y_range(-0.1, 0.1)
            .with_line("ε_RUD", t, s.column("eps_rud")?)?
            .with_line("ε_FE", t, s.column("eps_fe")?)?,
    )?;
    let [w0, w1] = sc.file.analysis.error_window;
    let fs = sc.file.timing.sim_rate_hz;
    let mut spectrum = Panel::new(format!(
        "single-sided amplitude of ε on [{w0}, {}) s",
        w1.min(duration)
    ))
    .with_x_label("f (Hz)")
    .with_y_label("rad")
    .with_x_range(0.0, 10.0);
    for (j, label) in ["RUD", "FE"].iter().enumerate() {
        let e = s.column(&format!("eps_{}", JOINTS[j]))?;
        let win = SampledSignal::uniform(e, 0.0, fs)?.window_half_open(w0, w1.min(duration))?;
        let (f, a) = amplitude_spectrum(win.values(), fs)?;
        let keep = f.iter().take_while(|x| **x <= 10.0).count();
        spectrum.add_line(format!("|ε_{label}|"), &f[..keep], &a[..keep])?;
    }
    fig.add_panel(spectrum)?;
    let te = record.estimates.column("t")?;
    let mut damping = Panel::new("damping estimates (true: 0.1 wrist, 0.05 exoskeleton)")
        .with_x_label("t (s)")
        .with_y_label("N m s/rad")
        .with_x_range(0.0, duration);
    for j in ["rud", "fe", "sp"] {
        damping.add_line(
            format!("b_{j}"),
            te,
            record.estimates.column(&format!("p_hat.damping.{j}"))?,
        )?;
    }
    fig.add_panel(damping)?;
    Ok(fig)
}

fn claims(sc: &TaweScenario, sum: &TaweSummary) -> Vec<Claim> {
    let mut out = Vec::new();
    if sc.kinematics == super::control::Kinematics::Known {
        if let Some(w) = sum.windows.last() {
            let holds = w.rms_rad.iter().all(|r| *r < CONVERGED_RMS);
            out.push(Claim {
                id: "fig6c.errors_converge".into(),
                statement: format!(
                    "Fig. 6(c): the tracking errors converge quickly (criterion: RMS ε on [{}, {}] s below {} mrad for RUD and FE)",
                    w.window_s[0], w.window_s[1], CONVERGED_RMS * 1e3
                ),
                measured: format!(
                    "RMS ε_RUD = {} mrad, ε_FE = {} mrad; max |ε| = {}, {} mrad",
                    num(w.rms_rad[0] * 1e3),
                    num(w.rms_rad[1] * 1e3),
                    num(w.max_abs_rad[0] * 1e3),
                    num(w.max_abs_rad[1] * 1e3)
                ),
                holds,
            });
        }
    }
    out.push(Claim {
        id: format!("{}.constraint_residual", sc.file.name),
        statement: format!(
            "the closed chain stays closed (criterion: max |r(q)| over the {} s run below {:e})",
            sum.duration_s, RESIDUAL_LIMIT
        ),
        measured: format!(
            "max |r(q)| = {:.3e} (after 1 s: {:.3e})",
            sum.max_constraint_residual, sum.max_constraint_residual_after_1s
        ),
        holds: sum.max_constraint_residual < RESIDUAL_LIMIT,
    });
    out
}

fn tables(sum: &TaweSummary) -> Vec<Table> {
    let mut t = Vec::new();
    t.push(Table {
        title: "Tracking errors ε = θ - r (mrad)".into(),
        header: [
            "window (s)",
            "RMS RUD",
            "RMS FE",
            "max |ε| RUD",
            "max |ε| FE",
            "mean RUD",
            "mean FE",
        ]
        .map(String::from)
        .to_vec(),
        rows: sum
            .windows
            .iter()
            .map(|w| {
                vec![
                    format!("[{}, {}]", w.window_s[0], w.window_s[1]),
                    num(w.rms_rad[0] * 1e3),
                    num(w.rms_rad[1] * 1e3),
                    num(w.max_abs_rad[0] * 1e3),
                    num(w.max_abs_rad[1] * 1e3),
                    num(w.mean_rad[0] * 1e3),
                    num(w.mean_rad[1] * 1e3),
                ]
            })
            .collect(),
    });
    if let Some(b) = &sum.tremor {
        let mut rows = vec![
            vec![
                format!(
                    "band RMS on [{}, {}) s",
                    b.final_window_s[0], b.final_window_s[1]
                ),
                num(b.final_rms_rad[0] * 1e3),
                num(b.final_rms_rad[1] * 1e3),
            ],
            vec![
                "band RMS on the error window".into(),
                num(b.window_rms_rad[0] * 1e3),
                num(b.window_rms_rad[1] * 1e3),
            ],
        ];
        for l in &b.lines {
            rows.push(vec![
                format!(
                    "amplitude at {} Hz{}",
                    l.frequency_hz,
                    if l.exact_bin { "" } else { " (nearest bin)" }
                ),
                num(l.amplitude_rad[0] * 1e3),
                num(l.amplitude_rad[1] * 1e3),
            ]);
        }
        t.push(Table {
            title: format!(
                "Tremor band {}-{} Hz of ε (mrad; ideal zero-phase band-pass, single-sided FFT amplitudes)",
                b.band_hz[0], b.band_hz[1]
            ),
            header: ["quantity", "RUD", "FE"].map(String::from).to_vec(),
            rows,
        });
    }
    let mut wki_rows = Vec::new();
    for (label, q) in [
        ("end of initialisation", &sum.wki_after_warmup),
        ("end of run", &sum.wki_after_run),
    ] {
        if let Some(q) = q {
            wki_rows.push(vec![
                label.to_string(),
                format!(
                    "{} / {} / {}",
                    num(q.mu0_euler_error_deg[0]),
                    num(q.mu0_euler_error_deg[1]),
                    num(q.mu0_euler_error_deg[2])
                ),
                num(q.mu0_angle_error_deg),
                num(q.d0_error_mm),
                num(q.d1_error_mm),
                num(q.c_w),
            ]);
        }
    }
    if !wki_rows.is_empty() {
        t.push(Table {
            title: "Wrist kinematic identification (true mu0 = Q([-10, 15, 5] deg), c_w ≈ 0.5 for the simulated wrist)".into(),
            header: [
                "when",
                "mu0 Euler error roll / pitch / yaw (deg)",
                "mu0 angle error (deg)",
                "|d0 error| (mm)",
                "|d1 error| (mm)",
                "c_w",
            ]
            .map(String::from)
            .to_vec(),
            rows: wki_rows,
        });
    }
    if let (Some(a), Some(r)) = (
        &sum.wrist_angle_error_rms_rad,
        &sum.wrist_rate_error_rms_rad_s,
    ) {
        t.push(Table {
            title: "Controller state from the filter: RMS of q_hat - q on the error window".into(),
            header: ["quantity", "RUD", "FE", "SP"].map(String::from).to_vec(),
            rows: vec![
                vec![
                    "wrist angle (mrad)".into(),
                    num(a[0] * 1e3),
                    num(a[1] * 1e3),
                    num(a[2] * 1e3),
                ],
                vec![
                    "wrist rate (mrad/s)".into(),
                    num(r[0] * 1e3),
                    num(r[1] * 1e3),
                    num(r[2] * 1e3),
                ],
            ],
        });
    }
    let est_rows = |v: &[super::analysis::EstimateTrace]| -> Vec<Vec<String>> {
        v.iter()
            .map(|e| vec![e.name.clone(), num(e.last), num(e.min), num(e.max)])
            .collect()
    };
    t.push(Table {
        title: "Damping estimates (true 0.1 on the wrist joints, 0.05 on the exoskeleton joints; the SP coordinate is dependent)".into(),
        header: ["parameter", "final", "min over run", "max over run"]
            .map(String::from)
            .to_vec(),
        rows: est_rows(&sum.damping),
    });
    t.push(Table {
        title: "Hand-block estimates (informational: the model class cannot represent the hand exactly, tawe D11; true mass 0.656 kg)".into(),
        header: ["parameter", "final", "min over run", "max over run"]
            .map(String::from)
            .to_vec(),
        rows: est_rows(&sum.hand),
    });
    t
}

/// Claims, tables, figure and summary of one scenario's record.
pub fn analyse(
    sc: &TaweScenario,
    record: &TaweRecord,
) -> Result<(TaweSummary, Analysis), SimError> {
    let sum = summarize(sc, record)?;
    let merit = serde_json::to_value(&sum).map_err(|e| io(&sc.path, e))?;
    let analysis = Analysis {
        merit,
        claims: claims(sc, &sum),
        tables: tables(&sum),
        figures: vec![FigureOut {
            stem: sc.file.name.clone(),
            figure: figure(sc, record)?,
            size: (1400, 1200),
        }],
    };
    Ok((sum, analysis))
}

/// Writes `timeseries.csv`, `estimates.csv`, the figure and `summary.json` into `dir`.
pub fn write_outputs(
    sc: &TaweScenario,
    record: &TaweRecord,
    analysis: &Analysis,
    dir: &Path,
) -> Result<Vec<String>, SimError> {
    std::fs::create_dir_all(dir).map_err(|source| SimError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut files = Vec::new();
    write_csv(
        &record.samples,
        sc.file.output.csv_stride,
        &dir.join("timeseries.csv"),
    )?;
    files.push("timeseries.csv".to_string());
    write_csv(&record.estimates, 1, &dir.join("estimates.csv"))?;
    files.push("estimates.csv".to_string());
    for f in &analysis.figures {
        f.figure
            .save_png(dir.join(format!("{}.png", f.stem)), f.size.0, f.size.1)?;
        f.figure
            .save_svg(dir.join(format!("{}.svg", f.stem)), f.size.0, f.size.1)?;
        files.push(format!("{}.png", f.stem));
        files.push(format!("{}.svg", f.stem));
    }
    files.push("summary.json".into());
    let doc = json!({
        "scenario": sc.file.name,
        "description": sc.file.description,
        "file": sc.path.display().to_string(),
        "experiment": "tawe",
        "kinematics": sc.file.kinematics,
        "signal_seeds": {
            "reference": sc.file.signals.seed,
            "tremor": sc.file.signals.seed + 1,
            "disturbance": sc.file.signals.seed + 2,
            "displacement_noise": sc.file.signals.seed + 3,
            "euler_noise": sc.file.signals.seed + 4,
        },
        "sim_rate_hz": sc.file.timing.sim_rate_hz,
        "control_rate_hz": sc.file.timing.control_rate_hz,
        "parameter_names": record.parameter_names,
        "final_estimates": record.final_estimates,
        "figures_of_merit": analysis.merit,
        "claims": analysis.claims,
        "outputs": files,
    });
    let path = dir.join("summary.json");
    let text = serde_json::to_string_pretty(&doc).map_err(|e| io(&path, e))?;
    std::fs::write(&path, text + "\n").map_err(|source| SimError::Io { path, source })?;
    Ok(files)
}

/// The report section of a scenario.
pub fn report_section(
    sc: &TaweScenario,
    analysis: &Analysis,
    output_dir: &str,
    wall_time_s: Option<f64>,
) -> ReportSection {
    let f = &sc.file;
    let d = &f.defects;
    let settings = format!(
        "{} kinematics; {} s{} at {} Hz (plant RK4, constrained dynamics, soft constraint 100) / {} Hz (controller{}); signal seed {} (reference), tremor {}, disturbance {}, noise {}; BMFLC {}; defect switches: BMFLC regressor {:?}, noise {:?}, c_w {:?}, damping velocity {:?}, constraint velocity product {:?}",
        match sc.kinematics {
            super::control::Kinematics::Known => "known",
            super::control::Kinematics::Identified => "identified (WKI)",
        },
        f.timing.duration_s,
        if sc.kinematics == super::control::Kinematics::Identified {
            format!(" after a {} s initialisation", f.timing.warmup_s)
        } else {
            String::new()
        },
        f.timing.sim_rate_hz,
        f.timing.control_rate_hz,
        if sc.kinematics == super::control::Kinematics::Identified {
            " and filter"
        } else {
            ""
        },
        f.signals.seed,
        if f.signals.tremor { "on" } else { "off" },
        if f.signals.disturbance { "on" } else { "off" },
        if f.signals.noise { "on" } else { "off" },
        match &sc.controller.bmflc {
            Some(b) => format!(
                "{} lines {}-{} Hz, Gamma_3^-1 = {}",
                b.frequencies_hz.len(),
                num(b.frequencies_hz[0]),
                num(*b.frequencies_hz.last().unwrap_or(&0.0)),
                b.gamma
            ),
            None => "off".into(),
        },
        d.bmflc_regressor,
        d.noise,
        d.c_w,
        d.damping_velocity,
        d.velocity_product
    );
    ReportSection {
        name: f.name.clone(),
        description: f.description.clone().unwrap_or_default(),
        scenario_file: sc.path.clone(),
        output_dir: output_dir.to_string(),
        figures: analysis.figures.iter().map(|x| x.stem.clone()).collect(),
        settings,
        claims: analysis.claims.clone(),
        tables: analysis.tables.clone(),
        wall_time_s,
    }
}

/// Loads, runs, analyses and writes one TAWE scenario into `dir`.
/// The WKI initialisation is taken from `cache` when another scenario of the process
/// already computed the same one.
pub fn execute(
    path: &Path,
    seed: Option<u64>,
    dir: &Path,
    cache: &WarmupCache,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<(TaweScenario, TaweSummary, Analysis), String> {
    let mut sc = TaweScenario::load(path, seed).map_err(|e| e.to_string())?;
    let record = run_scenario_cached(&mut sc, cache, progress)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    let (sum, analysis) = analyse(&sc, &record).map_err(|e| e.to_string())?;
    write_outputs(&sc, &record, &analysis, dir).map_err(|e| e.to_string())?;
    Ok((sc, sum, analysis))
}

fn band(s: &TaweSummary) -> Option<f64> {
    s.tremor.as_ref().map(|b| b.final_rms_both_rad)
}

/// The Fig. 6 (d)-(f) overview: tremor-band RMS of every WKI run, the ratios (e)/(d) and
/// (f)/(e) (paper: > 1 and < 1), the fine-grid and time-less BMFLC variants beside them,
/// and the per-frequency amplitudes. `None` without at least fig6d and fig6e.
pub fn fig6_overview(summaries: &[TaweSummary]) -> Option<ReportSection> {
    let find = |n: &str| summaries.iter().find(|s| s.name == n);
    let d = find("fig6d")?;
    let e = find("fig6e")?;
    let (bd, be) = (band(d)?, band(e)?);
    let mut claims = vec![Claim {
        id: "fig6e.tremor_increases_oscillation".into(),
        statement: "Fig. 6(e): tremor increases the error oscillations (criterion: tremor-band RMS of ε, both joints, last 40 s: (e)/(d) > 1)".into(),
        measured: format!(
            "(e) {} mrad / (d) {} mrad = {}",
            num(be * 1e3),
            num(bd * 1e3),
            num(be / bd)
        ),
        holds: be / bd > 1.0,
    }];
    let variants: Vec<(&str, &str, Option<f64>)> = vec![
        (
            "fig6f",
            "(f) / (e), paper grid linspace(2, 7, 16)",
            Some(1.0),
        ),
        (
            "fig6f_grid11",
            "(f, grid linspace(2, 7, 11)) / (e)",
            Some(FINE_GRID_RATIO),
        ),
        (
            "fig6f_timeless",
            "(f, reference time-less regressor) / (e)",
            None,
        ),
    ];
    let mut ratio_rows = vec![
        vec![
            "fig6d".into(),
            num(d.tremor.as_ref().map_or(f64::NAN, |b| b.final_rms_rad[0]) * 1e3),
            num(d.tremor.as_ref().map_or(f64::NAN, |b| b.final_rms_rad[1]) * 1e3),
            num(bd * 1e3),
            "(d)".into(),
        ],
        vec![
            "fig6e".into(),
            num(e.tremor.as_ref().map_or(f64::NAN, |b| b.final_rms_rad[0]) * 1e3),
            num(e.tremor.as_ref().map_or(f64::NAN, |b| b.final_rms_rad[1]) * 1e3),
            num(be * 1e3),
            format!("(e)/(d) = {}", num(be / bd)),
        ],
    ];
    let mut shown: Vec<&TaweSummary> = vec![e];
    for (name, label, limit) in variants {
        let Some(s) = find(name) else { continue };
        let Some(b) = band(s) else { continue };
        let ratio = b / be;
        let t = s.tremor.as_ref();
        ratio_rows.push(vec![
            name.into(),
            num(t.map_or(f64::NAN, |x| x.final_rms_rad[0]) * 1e3),
            num(t.map_or(f64::NAN, |x| x.final_rms_rad[1]) * 1e3),
            num(b * 1e3),
            format!("{label} = {}", num(ratio)),
        ]);
        shown.push(s);
        if let Some(limit) = limit {
            claims.push(Claim {
                id: format!("{name}.bmflc_reduces_tremor"),
                statement: if limit >= 1.0 {
                    "Fig. 6(f): the BMFLC reduces the oscillation amplitude (criterion: tremor-band RMS, both joints, last 40 s: (f)/(e) < 1)".into()
                } else {
                    format!("with a grid containing every tremor frequency the BMFLC cancels the tremor (criterion: (f)/(e) < {limit})")
                },
                measured: format!("{label} = {}", num(ratio)),
                holds: ratio < limit,
            });
        }
    }
    // The reference configuration (defects D1-D4 on), if run: (f_ref) / (e_ref).
    if let (Some(er), Some(fr)) = (find("fig6e_reference"), find("fig6f_reference")) {
        if let (Some(ber), Some(bfr)) = (band(er), band(fr)) {
            for (s, b, label) in [
                (er, ber, format!("(e_ref)/(e) = {}", num(ber / be))),
                (fr, bfr, format!("(f_ref)/(e_ref) = {}", num(bfr / ber))),
            ] {
                let t = s.tremor.as_ref();
                ratio_rows.push(vec![
                    s.name.clone(),
                    num(t.map_or(f64::NAN, |x| x.final_rms_rad[0]) * 1e3),
                    num(t.map_or(f64::NAN, |x| x.final_rms_rad[1]) * 1e3),
                    num(b * 1e3),
                    label,
                ]);
            }
        }
    }
    let mut tables = vec![Table {
        title: "Tremor-band (2-7 Hz) RMS of ε on the last 40 s of each 120 s run (mrad)".into(),
        header: ["run", "RUD", "FE", "both joints", "ratio"]
            .map(String::from)
            .to_vec(),
        rows: ratio_rows,
    }];
    if let Some(lines) = e.tremor.as_ref().map(|b| b.lines.len()) {
        let mut header = vec!["frequency (Hz)".to_string()];
        for s in &shown {
            header.push(format!("{} RUD", s.name));
            header.push(format!("{} FE", s.name));
        }
        let rows = (0..lines)
            .map(|k| {
                let mut row = vec![e
                    .tremor
                    .as_ref()
                    .map_or(String::new(), |b| num(b.lines[k].frequency_hz))];
                for s in &shown {
                    let a = s
                        .tremor
                        .as_ref()
                        .and_then(|b| b.lines.get(k))
                        .map_or([f64::NAN; 2], |l| l.amplitude_rad);
                    row.push(num(a[0] * 1e3));
                    row.push(num(a[1] * 1e3));
                }
                row
            })
            .collect();
        tables.push(Table {
            title: "FFT amplitude of ε at the tremor frequencies on [20, 120) s (mrad); 3, 4, 5, 6 Hz lie on the 16-line grid, 3.5, 4.5, 5.5 Hz midway between its lines".into(),
            header,
            rows,
        });
    }
    let mut damping_rows = Vec::new();
    for s in summaries
        .iter()
        .filter(|s| s.kinematics == "identified" || s.name == "fig6abc")
    {
        let get = |j: &str| {
            s.damping
                .iter()
                .find(|x| x.name == format!("damping.{j}"))
                .map_or((f64::NAN, f64::NAN, f64::NAN), |x| (x.last, x.min, x.max))
        };
        let (r, f) = (get("rud"), get("fe"));
        damping_rows.push(vec![
            s.name.clone(),
            format!("{} [{}, {}]", num(r.0), num(r.1), num(r.2)),
            format!("{} [{}, {}]", num(f.0), num(f.1), num(f.2)),
        ]);
    }
    let mut wki_rows = Vec::new();
    for s in summaries.iter().filter(|s| s.kinematics == "identified") {
        for (label, q) in [
            ("initialisation", &s.wki_after_warmup),
            ("run", &s.wki_after_run),
        ] {
            if let Some(q) = q {
                wki_rows.push(vec![
                    format!("{} (end of {label})", s.name),
                    num(q.mu0_angle_error_deg),
                    format!(
                        "{} / {} / {}",
                        num(q.mu0_euler_error_deg[0]),
                        num(q.mu0_euler_error_deg[1]),
                        num(q.mu0_euler_error_deg[2])
                    ),
                    num(q.d0_error_mm),
                    num(q.d1_error_mm),
                    num(q.c_w),
                ]);
            }
        }
    }
    tables.push(Table {
        title: "WKI errors at the end of the initialisation and of each run (true c_w of the simulated wrist ≈ 0.5)".into(),
        header: [
            "run",
            "mu0 angle error (deg)",
            "mu0 Euler error roll / pitch / yaw (deg)",
            "|d0 error| (mm)",
            "|d1 error| (mm)",
            "c_w",
        ]
        .map(String::from)
        .to_vec(),
        rows: wki_rows,
    });
    tables.push(Table {
        title: "Wrist damping estimates: final [min, max] over the run (true 0.1 N m s/rad; no leakage or projection in the adaptive laws)".into(),
        header: ["run", "b_RUD", "b_FE"].map(String::from).to_vec(),
        rows: damping_rows,
    });
    Some(ReportSection {
        name: "fig6_overview".into(),
        description: "Fig. 6 (d)-(f): tremor suppression across the WKI runs".into(),
        scenario_file: std::path::PathBuf::from("scenarios/fig6*.toml"),
        output_dir: String::new(),
        figures: Vec::new(),
        settings: "the runs fig6d, fig6e, fig6f, fig6f_grid11, fig6f_timeless and the reference-configuration runs share the signal seed, so every tremor run sees the same tremor draw".into(),
        claims,
        tables,
        wall_time_s: None,
    })
}
