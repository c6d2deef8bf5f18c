//! Figures of merit, paper claims and figure panels of the Arm4D experiments
//! (experiments.md §1.1-1.3, paper Figs. 2-4, Eq. 22) computed from closed-loop runs, plus a
//! generic tracking analysis for other scenarios.
//!
//! Conventions: eps = q - r at every 500 Hz sample; parameter errors p_hat - p_true; COM
//! estimate of a paper body `d_hat = sum_j c_j x_j / m_hat` (Eq. 21, x_j the tetrahedron
//! vertices in the carrying body's frame, c_4 = m - c_1 - c_2 - c_3); windows are closed
//! intervals of sample times; Fig. 4 torque metrics use the 250 Hz control-update samples.

use iorac_control::{Feedback, PlantModel};
use iorac_dynamics::{forward_kinematics, frame_pose, Data};
use nalgebra::{DMatrix, Vector3};
use serde_json::{json, Value};

use crate::metrics::SampledSignal;
use crate::plot::{Figure, Panel};
use crate::runner::{RunError, RunOutput};
use crate::scenario::{ExperimentKind, Scenario};

/// One claim of the paper next to what was measured.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Claim {
    /// Short identifier (e.g. `fig2.mass_within_5pct`).
    pub id: String,
    /// The claim in words, with the criterion used.
    pub statement: String,
    /// The measured numbers.
    pub measured: String,
    /// Whether the criterion holds.
    pub holds: bool,
}

/// A table for the report (Markdown).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Table {
    /// Caption.
    pub title: String,
    /// Column headers.
    pub header: Vec<String>,
    /// Rows of cells.
    pub rows: Vec<Vec<String>>,
}

/// A figure to save as `<stem>.png` and `<stem>.svg`.
#[derive(Clone, Debug)]
pub struct FigureOut {
    /// File stem.
    pub stem: String,
    /// The figure.
    pub figure: Figure,
    /// Size (px).
    pub size: (u32, u32),
}

/// Everything the report needs about one scenario.
#[derive(Clone, Debug)]
pub struct Analysis {
    /// Figures of merit (the content of summary.json, without the scenario header).
    pub merit: Value,
    /// Claims with their verdicts.
    pub claims: Vec<Claim>,
    /// Tables of figures of merit.
    pub tables: Vec<Table>,
    /// Figures.
    pub figures: Vec<FigureOut>,
}

/// Formats a number with 4 significant digits (scientific outside 1e-3 .. 1e5).
pub fn num(x: f64) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    let a = x.abs();
    if a == 0.0 {
        "0".into()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{x:.3e}")
    } else {
        let digits = (3 - a.log10().floor() as i32).max(0) as usize;
        format!("{x:.digits$}")
    }
}

fn out_err(what: &str, e: impl std::fmt::Display) -> RunError {
    RunError::Output {
        what: what.to_string(),
        message: e.to_string(),
    }
}

/// Column access for one run.
struct View<'a> {
    out: &'a RunOutput,
    rate: f64,
    nq: usize,
}

impl<'a> View<'a> {
    fn col(&self, name: &str) -> Result<&'a [f64], RunError> {
        self.out
            .recorder
            .column(name)
            .map_err(|e| out_err(&format!("run '{}'", self.out.name), e))
    }
    fn t(&self) -> Result<&'a [f64], RunError> {
        self.col("t")
    }
    fn eps(&self, j: usize) -> Result<Vec<f64>, RunError> {
        let q = self.col(&format!("q{}", j + 1))?;
        let r = self.col(&format!("r{}", j + 1))?;
        Ok(q.iter().zip(r).map(|(a, b)| a - b).collect())
    }
    fn p_hat(&self, name: &str) -> Result<&'a [f64], RunError> {
        self.col(&format!("p_hat.{name}"))
    }
    fn window_rms(&self, v: &[f64], w: [f64; 2]) -> Result<f64, RunError> {
        let s = SampledSignal::uniform(v, 0.0, self.rate)?;
        Ok(s.window(w[0], w[1])?.rms()?)
    }
    fn window_max(&self, v: &[f64], w: [f64; 2]) -> Result<f64, RunError> {
        let s = SampledSignal::uniform(v, 0.0, self.rate)?;
        Ok(s.window(w[0], w[1])?.max_abs()?)
    }
    /// Value at the sample nearest to `t`.
    fn at(&self, v: &[f64], t: f64) -> f64 {
        let k = ((t * self.rate).round().max(0.0) as usize).min(v.len().saturating_sub(1));
        v[k]
    }
}

/// Positions of a paper block's vertices in its body frame, and the block's offset in p.
struct PaperBlockInfo {
    name: String,
    offset: usize,
    vertices: [Vector3<f64>; 4],
}

fn paper_blocks(scenario: &Scenario) -> Result<Vec<PaperBlockInfo>, RunError> {
    let plant = &scenario.controller_plant;
    let model = plant.model();
    let mut data = Data::new(model);
    forward_kinematics(model, &mut data, &vec![0.0; model.nq()])
        .map_err(|e| out_err("vertex positions", e))?;
    let mut out = Vec::new();
    for (b, &off) in plant.blocks().iter().zip(plant.block_offsets()) {
        if let iorac_control::ParameterBlock::PaperBody {
            name,
            body,
            vertices,
        } = b
        {
            let pose = *data
                .body_pose(*body)
                .ok_or_else(|| out_err("vertex positions", format!("body {body} has no pose")))?;
            let mut x = [Vector3::zeros(); 4];
            for (j, &f) in vertices.iter().enumerate() {
                let fp = frame_pose(model, &data, f).map_err(|e| out_err("vertex positions", e))?;
                x[j] = pose.rotation.transpose() * (fp.translation - pose.translation);
            }
            out.push(PaperBlockInfo {
                name: name.clone(),
                offset: off,
                vertices: x,
            });
        }
    }
    Ok(out)
}

/// COM (m, in the carrying body's frame) of the `block`-th paper-body block of `scenario`
/// for the block's 7 parameters `p` (Eq. 21: `sum_j c_j x_j / m`); `None` if there is no
/// such block or `p` is not 7 long.
pub fn paper_body_com(scenario: &Scenario, block: usize, p: &[f64]) -> Option<Vector3<f64>> {
    let blocks = paper_blocks(scenario).ok()?;
    let info = blocks.get(block)?;
    (p.len() == 7).then(|| com(&info.vertices, p))
}

/// COM of a paper body from its 7 parameters (NaN for zero mass).
fn com(vertices: &[Vector3<f64>; 4], p: &[f64]) -> Vector3<f64> {
    let c = [p[4], p[5], p[6], p[0] - p[4] - p[5] - p[6]];
    let mut s = Vector3::zeros();
    for j in 0..4 {
        s += vertices[j] * c[j];
    }
    s / p[0]
}

/// Time series of the COM error of a paper block (3 components), per sample.
fn com_error(
    view: &View,
    info: &PaperBlockInfo,
    p_true: &[f64],
) -> Result<[Vec<f64>; 3], RunError> {
    let names = ["m", "phi_xx", "phi_yy", "phi_zz", "c1", "c2", "c3"];
    let cols: Vec<&[f64]> = names
        .iter()
        .map(|n| view.p_hat(&format!("{}.{n}", info.name)))
        .collect::<Result<_, _>>()?;
    let d_true = com(&info.vertices, &p_true[info.offset..info.offset + 7]);
    let len = cols[0].len();
    let mut out = [
        Vec::with_capacity(len),
        Vec::with_capacity(len),
        Vec::with_capacity(len),
    ];
    let mut p = [0.0; 7];
    for k in 0..len {
        for (i, c) in cols.iter().enumerate() {
            p[i] = c[k];
        }
        let d = com(&info.vertices, &p) - d_true;
        for i in 0..3 {
            out[i].push(d[i]);
        }
    }
    Ok(out)
}

fn param_error(view: &View, scenario: &Scenario, name: &str) -> Result<Vec<f64>, RunError> {
    let i = scenario
        .parameter_names
        .iter()
        .position(|n| n == name)
        .ok_or_else(|| out_err("analysis", format!("no parameter '{name}'")))?;
    let truth = scenario.p_true[i];
    if !truth.is_finite() {
        return Err(out_err(
            "analysis",
            format!("parameter '{name}' has no p_true in the scenario"),
        ));
    }
    Ok(view.p_hat(name)?.iter().map(|p| p - truth).collect())
}

fn p_true_of(scenario: &Scenario, name: &str) -> f64 {
    scenario
        .parameter_names
        .iter()
        .position(|n| n == name)
        .map_or(f64::NAN, |i| scenario.p_true[i])
}

/// Analyses the runs of `scenario` according to its experiment kind.
pub fn analyse(scenario: &Scenario, runs: &[RunOutput]) -> Result<Analysis, RunError> {
    if runs.is_empty() {
        return Err(out_err("analysis", "no runs"));
    }
    match scenario.file.experiment {
        ExperimentKind::Arm4dFig2 => fig2(scenario, runs),
        ExperimentKind::Arm4dFig3 => fig3(scenario, runs),
        ExperimentKind::Arm4dFig4 => fig4(scenario, runs),
        ExperimentKind::Generic => generic(scenario, runs),
    }
}

fn view<'a>(scenario: &Scenario, out: &'a RunOutput) -> View<'a> {
    View {
        out,
        rate: scenario.file.timing.sim_rate_hz,
        nq: scenario.nq(),
    }
}

fn duration(scenario: &Scenario) -> f64 {
    scenario.time_of(scenario.samples)
}

/// Per-joint RMS eps over a window, as a JSON array.
fn rms_per_joint(v: &View, w: [f64; 2]) -> Result<Vec<f64>, RunError> {
    (0..v.nq).map(|j| v.window_rms(&v.eps(j)?, w)).collect()
}

fn tracking_panels(
    v: &View,
    scenario: &Scenario,
    window: [f64; 2],
    figure: &mut Figure,
) -> Result<(), RunError> {
    let t = v.t()?;
    let q0 = &scenario.file.initial.q;
    for (j, q0j) in q0.iter().enumerate().take(v.nq) {
        let q: Vec<f64> = v
            .col(&format!("q{}", j + 1))?
            .iter()
            .map(|x| x - q0j)
            .collect();
        let r: Vec<f64> = v
            .col(&format!("r{}", j + 1))?
            .iter()
            .map(|x| x - q0j)
            .collect();
        let panel = Panel::new(format!("({}) joint {}", (b'a' + j as u8) as char, j + 1))
            .with_x_label("t (s)")
            .with_y_label(format!("θ{0} - θ{0}(0), r{0} - θ{0}(0) (rad)", j + 1))
            .with_x_range(window[0], window[1])
            .with_line(format!("θ{}", j + 1), t, &q)?
            .with_dashed_line(format!("r{}", j + 1), t, &r)?;
        figure.add_panel(panel)?;
    }
    Ok(())
}

fn error_panel(
    v: &View,
    title: &str,
    window: [f64; 2],
    y: Option<[f64; 2]>,
) -> Result<Panel, RunError> {
    let t = v.t()?;
    let mut p = Panel::new(title)
        .with_x_label("t (s)")
        .with_y_label("ε (rad)")
        .with_x_range(window[0], window[1]);
    if let Some(y) = y {
        p = p.with_y_range(y[0], y[1]);
    }
    for j in 0..v.nq {
        p.add_line(format!("ε{}", j + 1), t, &v.eps(j)?)?;
    }
    Ok(p)
}

// ---------------------------------------------------------------------------------------
// Fig. 2

fn fig2(scenario: &Scenario, runs: &[RunOutput]) -> Result<Analysis, RunError> {
    let a = &scenario.file.analysis;
    let v = view(scenario, &runs[0]);
    let t = v.t()?;
    let t_end = duration(scenario);
    let blocks = paper_blocks(scenario)?;
    let body = blocks.first().ok_or_else(|| {
        out_err(
            "fig2 analysis",
            "the scenario needs one paper_body block (body 2)",
        )
    })?;
    let b = &body.name;
    let m_true = p_true_of(scenario, &format!("{b}.m"));
    let m_err = param_error(&v, scenario, &format!("{b}.m"))?;
    let phi_err: Vec<Vec<f64>> = ["phi_xx", "phi_yy", "phi_zz"]
        .iter()
        .map(|n| param_error(&v, scenario, &format!("{b}.{n}")))
        .collect::<Result<_, _>>()?;
    let d_err = com_error(&v, body, &scenario.p_true)?;
    // tracking
    let mut windows = Vec::new();
    for w in &a.error_windows {
        windows.push(json!({"window_s": w, "rms_eps_rad": rms_per_joint(&v, *w)?}));
    }
    let settle = [a.settle_after_s, t_end];
    let max_after: Vec<f64> = (0..v.nq)
        .map(|j| v.window_max(&v.eps(j)?, settle))
        .collect::<Result<_, _>>()?;
    // mass error
    let tol = a.mass_tolerance * m_true.abs();
    let first_below = m_err.iter().position(|e| e.abs() < tol).map(|k| t[k]);
    let last_above = m_err.iter().rposition(|e| e.abs() >= tol);
    let stays_below_from = match last_above {
        None => Some(0.0),
        Some(k) if k + 1 < t.len() => Some(t[k + 1]),
        Some(_) => None,
    };
    let samples: Vec<Value> = a
        .sample_times_s
        .iter()
        .filter(|&&s| s <= t_end + 1e-9)
        .map(|&s| {
            let d: Vec<f64> = (0..3).map(|i| v.at(&d_err[i], s)).collect();
            let phi: Vec<f64> = (0..3).map(|i| v.at(&phi_err[i], s)).collect();
            json!({
                "t_s": s,
                "m_error_kg": v.at(&m_err, s),
                "phi_error_kgm2": phi,
                "phi_error_over_initial": (0..3).map(|i| phi[i] / phi_err[i][0]).collect::<Vec<_>>(),
                "com_error_m": d,
                "com_error_norm_m": (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt(),
            })
        })
        .collect();
    let d_true_norm = com(
        &body.vertices,
        &scenario.p_true[body.offset..body.offset + 7],
    )
    .norm();
    let merit = json!({
        "tracking": {"windows": windows, "max_abs_eps_after_s": a.settle_after_s, "max_abs_eps_rad": max_after},
        "mass": {
            "m_true_kg": m_true,
            "tolerance_kg": tol,
            "first_time_below_s": first_below,
            "below_from_s": stays_below_from,
        },
        "parameter_errors": samples,
        "com_true_norm_m": d_true_norm,
    });
    // claims
    let early = rms_per_joint(&v, a.error_windows.first().copied().unwrap_or([0.0, 60.0]))?;
    let late_w = [t_end - 60.0f64.min(t_end / 2.0), t_end];
    let late = rms_per_joint(&v, late_w)?;
    let ratios: Vec<f64> = early.iter().zip(&late).map(|(e, l)| l / e).collect();
    let mut claims = vec![Claim {
        id: "fig2.tracking_converges".into(),
        statement: format!(
            "Tracking errors converge: per-joint RMS ε on the last window [{}, {}] s is below 10 % of the RMS on [{}, {}] s",
            num(late_w[0]),
            num(late_w[1]),
            num(a.error_windows.first().map_or(0.0, |w| w[0])),
            num(a.error_windows.first().map_or(60.0, |w| w[1]))
        ),
        measured: format!(
            "late/early RMS ratio per joint: {}; max |ε| after {} s: {} rad",
            list(&ratios),
            num(a.settle_after_s),
            list(&max_after)
        ),
        holds: ratios.iter().all(|r| *r < 0.1),
    }];
    claims.push(Claim {
        id: "fig2.mass_within_tolerance".into(),
        statement: format!(
            "m̃2 converges quickly: |m̂2 - m2| < {} % of m2 ({} kg) from some time ≤ {} s on",
            num(100.0 * a.mass_tolerance),
            num(tol),
            num(a.mass_deadline_s)
        ),
        measured: format!(
            "first below at {} s, below from {} s on (m̃2(0) = {} kg, m̃2({} s) = {} kg)",
            first_below.map_or("never".into(), num),
            stays_below_from.map_or("never".into(), num),
            num(m_err[0]),
            num(t_end),
            num(*m_err.last().unwrap_or(&f64::NAN))
        ),
        holds: stays_below_from.is_some_and(|s| s <= a.mass_deadline_s),
    });
    let phi_norm = |k: usize| (0..3).map(|i| phi_err[i][k].powi(2)).sum::<f64>().sqrt();
    let d_norm = |k: usize| (0..3).map(|i| d_err[i][k].powi(2)).sum::<f64>().sqrt();
    let k_end = t.len() - 1;
    let k_mid = ((t_end / 3.0) * v.rate).round() as usize;
    claims.push(Claim {
        id: "fig2.phi_com_converge".into(),
        statement: "φ̃2 and d̃2 converge (more slowly): at the end ‖φ̃2‖ < 25 % of ‖φ̃2(0)‖ and ‖d̃2‖ < 25 % of ‖d2‖, both smaller than at T/3".into(),
        measured: format!(
            "‖φ̃2‖: {} (t = 0), {} (t = {} s), {} (t = {} s) kg m²; ‖d̃2‖: {} (t = {} s), {} (t = {} s) m, ‖d2‖ = {} m",
            num(phi_norm(0)),
            num(phi_norm(k_mid)),
            num(t[k_mid]),
            num(phi_norm(k_end)),
            num(t_end),
            num(d_norm(k_mid)),
            num(t[k_mid]),
            num(d_norm(k_end)),
            num(t_end),
            num(d_true_norm)
        ),
        holds: phi_norm(k_end) < 0.25 * phi_norm(0)
            && d_norm(k_end) < 0.25 * d_true_norm
            && phi_norm(k_end) < phi_norm(k_mid)
            && d_norm(k_end) < d_norm(k_mid),
    });
    // tables
    let mut tracking = Table {
        title: "Fig. 2 tracking: per-joint RMS ε and max |ε| (rad)".into(),
        header: vec![
            "quantity".into(),
            "joint 1".into(),
            "joint 2".into(),
            "joint 3".into(),
            "joint 4".into(),
        ],
        rows: Vec::new(),
    };
    for w in &a.error_windows {
        let r = rms_per_joint(&v, *w)?;
        tracking.rows.push(row(
            format!("RMS ε on [{}, {}] s", num(w[0]), num(w[1])),
            &r,
        ));
    }
    tracking.rows.push(row(
        format!("max |ε| on [{}, {}] s", num(settle[0]), num(settle[1])),
        &max_after,
    ));
    let mut params = Table {
        title: "Fig. 2 parameter errors (m̃2 kg, φ̃2 kg m², d̃2 m)".into(),
        header: vec![
            "t (s)".into(),
            "m̃2".into(),
            "φ̃2,xx".into(),
            "φ̃2,yy".into(),
            "φ̃2,zz".into(),
            "d̃2,x".into(),
            "d̃2,y".into(),
            "d̃2,z".into(),
        ],
        rows: Vec::new(),
    };
    let mut times = vec![0.0];
    times.extend(
        a.sample_times_s
            .iter()
            .copied()
            .filter(|&s| s <= t_end + 1e-9),
    );
    for &s in &times {
        let mut r = vec![num(s), num(v.at(&m_err, s))];
        r.extend((0..3).map(|i| num(v.at(&phi_err[i], s))));
        r.extend((0..3).map(|i| num(v.at(&d_err[i], s))));
        params.rows.push(r);
    }
    // figure
    let mut figure =
        Figure::new(4, 2)?.with_title(format!("{}: {}", scenario.file.name, fig_title(scenario)));
    tracking_panels(&v, scenario, [0.0, 60.0f64.min(t_end)], &mut figure)?;
    figure.add_panel(error_panel(
        &v,
        "(e) tracking errors",
        [0.0, 60.0f64.min(t_end)],
        Some([-0.4, 0.5]),
    )?)?;
    figure.add_panel(
        Panel::new("(f) mass error")
            .with_x_label("t (s)")
            .with_y_label("m2 error (kg)")
            .with_x_range(0.0, 60.0f64.min(t_end))
            .with_y_range(-8.0, 2.0)
            .with_line("m2 error", t, &m_err)?,
    )?;
    let mut g = Panel::new("(g) inertia errors")
        .with_x_label("t (s)")
        .with_y_label("φ2 error (kg m²)")
        .with_x_range(0.0, t_end)
        .with_y_range(-1.0, 0.5);
    for (i, n) in ["xx", "yy", "zz"].iter().enumerate() {
        g.add_line(format!("φ2,{n} error"), t, &phi_err[i])?;
    }
    figure.add_panel(g)?;
    let mut h = Panel::new("(h) COM errors")
        .with_x_label("t (s)")
        .with_y_label("d2 error (m)")
        .with_x_range(0.0, t_end)
        .with_y_range(-0.1, 0.2);
    for (i, n) in ["x", "y", "z"].iter().enumerate() {
        h.add_line(format!("d2,{n} error"), t, &d_err[i])?;
    }
    figure.add_panel(h)?;
    Ok(Analysis {
        merit,
        claims,
        tables: vec![tracking, params],
        figures: vec![FigureOut {
            stem: scenario.file.name.clone(),
            figure,
            size: (1600, 2000),
        }],
    })
}

fn fig_title(scenario: &Scenario) -> String {
    scenario.file.description.clone().unwrap_or_default()
}

fn list(v: &[f64]) -> String {
    format!(
        "[{}]",
        v.iter().map(|x| num(*x)).collect::<Vec<_>>().join(", ")
    )
}

fn row(label: String, v: &[f64]) -> Vec<String> {
    let mut r = vec![label];
    r.extend(v.iter().map(|x| num(*x)));
    r
}

// ---------------------------------------------------------------------------------------
// Fig. 3

/// Singular values and right singular vectors of a matrix, descending.
fn svd(a: DMatrix<f64>) -> Result<(Vec<f64>, DMatrix<f64>), RunError> {
    let s = a.svd(false, true);
    let vt = s
        .v_t
        .ok_or_else(|| out_err("identifiability", "SVD without V"))?;
    Ok((s.singular_values.iter().copied().collect(), vt.transpose()))
}

fn fig3(scenario: &Scenario, runs: &[RunOutput]) -> Result<Analysis, RunError> {
    let a = &scenario.file.analysis;
    let v = view(scenario, &runs[0]);
    let t = v.t()?;
    let t_end = duration(scenario);
    let blocks = paper_blocks(scenario)?;
    if blocks.len() < 2 {
        return Err(out_err(
            "fig3 analysis",
            "the scenario needs two paper_body blocks [body 1, body 2]",
        ));
    }
    let (b1, b2) = (&blocks[0].name, &blocks[1].name);
    let pe = |n: &str| param_error(&v, scenario, n);
    let m1 = pe(&format!("{b1}.m"))?;
    let m2 = pe(&format!("{b2}.m"))?;
    let phi: Vec<Vec<f64>> = [b1, b2]
        .iter()
        .flat_map(|b| {
            ["phi_xx", "phi_yy", "phi_zz"]
                .iter()
                .map(move |n| format!("{b}.{n}"))
        })
        .map(|n| pe(&n))
        .collect::<Result<_, _>>()?;
    // phi = [1xx, 1yy, 1zz, 2xx, 2yy, 2zz]
    let cphi_err: Vec<Vec<f64>> = vec![
        phi[4].iter().zip(&phi[5]).map(|(a, b)| a - b).collect(),
        phi[1].iter().zip(&phi[5]).map(|(a, b)| a + b).collect(),
        phi[2].iter().zip(&phi[5]).map(|(a, b)| a + b).collect(),
    ];
    let pt = |n: &str| p_true_of(scenario, n);
    let phi_true: Vec<f64> = [b1, b2]
        .iter()
        .flat_map(|b| {
            ["phi_xx", "phi_yy", "phi_zz"]
                .iter()
                .map(move |n| format!("{b}.{n}"))
        })
        .map(|n| pt(&n))
        .collect();
    let cphi_true = [
        phi_true[4] - phi_true[5],
        phi_true[1] + phi_true[5],
        phi_true[2] + phi_true[5],
    ];
    let d1 = com_error(&v, &blocks[0], &scenario.p_true)?;
    let d2 = com_error(&v, &blocks[1], &scenario.p_true)?;
    let norm3 = |d: &[Vec<f64>; 3]| -> Vec<f64> {
        (0..d[0].len())
            .map(|k| (d[0][k].powi(2) + d[1][k].powi(2) + d[2][k].powi(2)).sqrt())
            .collect()
    };
    let (d1n, d2n) = (norm3(&d1), norm3(&d2));
    let late_w = [t_end / 2.0, t_end];
    let rms_late = rms_per_joint(&v, late_w)?;
    let end = |x: &[f64]| *x.last().unwrap_or(&f64::NAN);
    let mut times = vec![0.0];
    times.extend(
        a.sample_times_s
            .iter()
            .copied()
            .filter(|&s| s <= t_end + 1e-9),
    );
    let phi_names = ["φ̃1,xx", "φ̃1,yy", "φ̃1,zz", "φ̃2,xx", "φ̃2,yy", "φ̃2,zz"];
    let mut est = Table {
        title: "Fig. 3 estimation errors (kg, kg m², m)".into(),
        header: {
            let mut h = vec!["t (s)".into(), "m̃1".into(), "m̃2".into()];
            h.extend(phi_names.iter().map(|s| s.to_string()));
            h.extend(
                ["c̃φ,1", "c̃φ,2", "c̃φ,3", "‖d̃1‖", "‖d̃2‖"]
                    .iter()
                    .map(|s| s.to_string()),
            );
            h
        },
        rows: Vec::new(),
    };
    let mut samples = Vec::new();
    for &s in &times {
        let mut r = vec![num(s), num(v.at(&m1, s)), num(v.at(&m2, s))];
        r.extend(phi.iter().map(|p| num(v.at(p, s))));
        r.extend(cphi_err.iter().map(|p| num(v.at(p, s))));
        r.push(num(v.at(&d1n, s)));
        r.push(num(v.at(&d2n, s)));
        est.rows.push(r);
        samples.push(json!({
            "t_s": s,
            "m1_error_kg": v.at(&m1, s),
            "m2_error_kg": v.at(&m2, s),
            "phi_error_kgm2": phi.iter().map(|p| v.at(p, s)).collect::<Vec<_>>(),
            "c_phi_error_kgm2": cphi_err.iter().map(|p| v.at(p, s)).collect::<Vec<_>>(),
            "com1_error_norm_m": v.at(&d1n, s),
            "com2_error_norm_m": v.at(&d2n, s),
        }));
    }
    // identifiability
    let ident = identifiability(scenario, &runs[0], &v)?;
    let cphi_end: Vec<f64> = cphi_err.iter().map(|c| end(c)).collect();
    let cphi_rel: Vec<f64> = cphi_end
        .iter()
        .zip(&cphi_true)
        .map(|(e, c)| e.abs() / c.abs())
        .collect();
    let phi2zz_end = end(&phi[5]);
    let mut claims = vec![Claim {
        id: "fig3.c_phi_converges".into(),
        statement: format!(
            "c̃φ (Eq. 22) converges: |c̃φ,k(T)| < {} % of |cφ,k| for k = 1, 2, 3",
            num(100.0 * a.c_phi_tolerance)
        ),
        measured: format!(
            "c̃φ(T = {} s) = {} kg m² (cφ = {}), relative {}; c̃φ(0) = {}",
            num(t_end),
            list(&cphi_end),
            list(&cphi_true),
            list(&cphi_rel),
            list(&cphi_err.iter().map(|c| c[0]).collect::<Vec<_>>())
        ),
        holds: cphi_rel.iter().all(|r| *r < a.c_phi_tolerance),
    }];
    claims.push(Claim {
        id: "fig3.phi2zz_does_not_converge".into(),
        statement: format!(
            "φ̃2,zz does not converge to zero: |φ̃2,zz(T)| > {} % of φ2,zz",
            num(100.0 * a.phi_zz_stall_fraction)
        ),
        measured: format!(
            "φ̃2,zz(T) = {} kg m² (φ2,zz = {}, φ̃2,zz(0) = {}; {} % of φ2,zz)",
            num(phi2zz_end),
            num(phi_true[5]),
            num(phi[5][0]),
            num(100.0 * phi2zz_end.abs() / phi_true[5])
        ),
        holds: phi2zz_end.abs() > a.phi_zz_stall_fraction * phi_true[5].abs(),
    });
    claims.push(ident.claim.clone());
    claims.push(Claim {
        id: "fig3.tracking_good".into(),
        statement: "Tracking stays good without parameter convergence: per-joint RMS ε on the second half below 0.05 rad".into(),
        measured: format!("RMS ε on [{}, {}] s: {} rad", num(late_w[0]), num(late_w[1]), list(&rms_late)),
        holds: rms_late.iter().all(|r| *r < 0.05),
    });
    let merit = json!({
        "tracking": {"window_s": late_w, "rms_eps_rad": rms_late},
        "c_phi_true_kgm2": cphi_true,
        "estimation_errors": samples,
        "identifiability": ident.json,
    });
    // figure
    let w = [0.0, t_end];
    let mut figure =
        Figure::new(2, 2)?.with_title(format!("{}: {}", scenario.file.name, fig_title(scenario)));
    figure.add_panel(
        Panel::new("(a) mass errors")
            .with_x_label("t (s)")
            .with_y_label("m error (kg)")
            .with_x_range(w[0], w[1])
            .with_y_range(-2.0, 2.0)
            .with_line("m1 error", t, &m1)?
            .with_line("m2 error", t, &m2)?,
    )?;
    figure.add_panel(
        Panel::new("(b) inertia errors (φ entries)")
            .with_x_label("t (s)")
            .with_y_label("φ error (kg m²)")
            .with_x_range(w[0], w[1])
            .with_y_range(-2.0, 2.0)
            .with_line("φ1,xx error", t, &phi[0])?
            .with_line("φ2,xx error", t, &phi[3])?
            .with_line("φ2,zz error", t, &phi[5])?,
    )?;
    figure.add_panel(
        Panel::new("(c) cφ errors (Eq. 22)")
            .with_x_label("t (s)")
            .with_y_label("cφ error (kg m²)")
            .with_x_range(w[0], w[1])
            .with_line("cφ,1 error", t, &cphi_err[0])?
            .with_line("cφ,2 error", t, &cphi_err[1])?
            .with_line("cφ,3 error", t, &cphi_err[2])?,
    )?;
    figure.add_panel(
        Panel::new("(d) COM error norms")
            .with_x_label("t (s)")
            .with_y_label("|d error| (m)")
            .with_x_range(w[0], w[1])
            .with_y_range(-0.1, 0.2)
            .with_line("|d1 error|", t, &d1n)?
            .with_line("|d2 error|", t, &d2n)?,
    )?;
    Ok(Analysis {
        merit,
        claims,
        tables: vec![
            est,
            ident.singular_table,
            ident.null_table,
            ident.combination_table,
            ident.inertia_table,
        ],
        figures: vec![FigureOut {
            stem: scenario.file.name.clone(),
            figure,
            size: (1600, 1200),
        }],
    })
}

struct Identifiability {
    json: Value,
    claim: Claim,
    singular_table: Table,
    null_table: Table,
    combination_table: Table,
    inertia_table: Table,
}

/// Numerical identifiability (paper Eq. 22): SVD of `[J_p(t_k)^T]` stacked over the run's
/// snapshots; near-zero singular values give the unidentifiable directions; a combination
/// `a^T p` is identifiable iff `a` is orthogonal to all of them. Also the rank of dM/dphi
/// over poses of the run (experiments.md §1.2) and |M(p + s n) - M(p)| along the null
/// direction.
fn identifiability(
    scenario: &Scenario,
    out: &RunOutput,
    v: &View,
) -> Result<Identifiability, RunError> {
    let names = &scenario.parameter_names;
    let np = names.len();
    let snaps = &out.regressors;
    if snaps.len() < 2 {
        return Err(out_err(
            "identifiability",
            "the run kept fewer than two J_p snapshots; set output.regressor_every_s > 0",
        ));
    }
    let y = snaps.stacked_transposes();
    let (sv, vmat) = svd(y)?;
    let smax = sv.first().copied().unwrap_or(0.0);
    let thresh = scenario.file.analysis.singular_value_threshold * smax;
    let null: Vec<usize> = (0..sv.len()).filter(|&i| sv[i] <= thresh).collect();
    let idx = |n: &str| names.iter().position(|x| x == n);
    let blocks = paper_blocks(scenario)?;
    let (b1, b2) = (&blocks[0].name, &blocks[1].name);
    let unit = |pairs: &[(String, f64)]| -> Option<nalgebra::DVector<f64>> {
        let mut a = nalgebra::DVector::zeros(np);
        for (n, c) in pairs {
            a[idx(n)?] = *c;
        }
        Some(a)
    };
    let p = |b: &str, n: &str| format!("{b}.{n}");
    let mut combos: Vec<(String, nalgebra::DVector<f64>)> = Vec::new();
    for (label, pairs) in [
        (
            "c_φ,1 = φ2,yy - φ2,zz",
            vec![(p(b2, "phi_yy"), 1.0), (p(b2, "phi_zz"), -1.0)],
        ),
        (
            "c_φ,2 = φ1,yy + φ2,zz",
            vec![(p(b1, "phi_yy"), 1.0), (p(b2, "phi_zz"), 1.0)],
        ),
        (
            "c_φ,3 = φ1,zz + φ2,zz",
            vec![(p(b1, "phi_zz"), 1.0), (p(b2, "phi_zz"), 1.0)],
        ),
    ] {
        if let Some(a) = unit(&pairs) {
            combos.push((label.to_string(), a));
        }
    }
    for (i, n) in names.iter().enumerate() {
        let mut a = nalgebra::DVector::zeros(np);
        a[i] = 1.0;
        combos.push((n.clone(), a));
    }
    let null_vectors: Vec<nalgebra::DVector<f64>> =
        null.iter().map(|&i| vmat.column(i).into_owned()).collect();
    // projection of a (unit) onto the null space
    let leak = |a: &nalgebra::DVector<f64>| -> f64 {
        let an = a.normalize();
        null_vectors
            .iter()
            .map(|n| n.dot(&an).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let mut combination_table = Table {
        title: format!(
            "Fig. 3 identifiability of combinations a^T p: |projection of a/|a| on the null space| ({} near-zero singular value(s), threshold {} σ_max)",
            null.len(),
            num(scenario.file.analysis.singular_value_threshold)
        ),
        header: vec!["combination".into(), "null-space component".into(), "identifiable".into()],
        rows: Vec::new(),
    };
    let mut combo_json = Vec::new();
    for (label, a) in &combos {
        let l = leak(a);
        let ok = l < 1e-6;
        combination_table.rows.push(vec![
            label.clone(),
            num(l),
            if ok { "yes".into() } else { "no".into() },
        ]);
        combo_json.push(json!({"combination": label, "null_component": l, "identifiable": ok}));
    }
    // expected null direction (-1, -1, +1, +1) on (phi1_yy, phi1_zz, phi2_yy, phi2_zz)
    let expected = unit(&[
        (p(b1, "phi_yy"), -1.0),
        (p(b1, "phi_zz"), -1.0),
        (p(b2, "phi_yy"), 1.0),
        (p(b2, "phi_zz"), 1.0),
    ])
    .map(|x| x.normalize());
    // Is the expected direction inside the null space? Residual of its projection.
    let project = |a: &nalgebra::DVector<f64>| -> nalgebra::DVector<f64> {
        let mut p = nalgebra::DVector::zeros(np);
        for n in &null_vectors {
            p += n * n.dot(a);
        }
        p
    };
    let residual = expected
        .as_ref()
        .map_or(f64::NAN, |e| (e - project(e)).norm());
    // Further unidentifiable directions: the null space orthogonal to the expected one.
    let mut extra: Vec<nalgebra::DVector<f64>> = Vec::new();
    for n in &null_vectors {
        let mut r = n.clone();
        if let Some(e) = &expected {
            r -= e * e.dot(&r);
        }
        for x in &extra {
            r -= x * x.dot(&r);
        }
        if r.norm() > 1e-6 {
            extra.push(r.normalize());
        }
    }
    let describe = |a: &nalgebra::DVector<f64>| -> String {
        // sign convention: first non-negligible entry positive
        let k = a.iter().position(|x| x.abs() > 1e-6).unwrap_or(0);
        let s = if a[k] < 0.0 { -1.0 } else { 1.0 };
        a.iter()
            .enumerate()
            .filter(|(_, x)| x.abs() > 1e-6)
            .map(|(i, x)| format!("{} {}", num(s * x), names[i]))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let cphi_leaks: Vec<f64> = combos.iter().take(3).map(|(_, a)| leak(a)).collect();
    let xx_leaks: Vec<f64> = [p(b1, "phi_xx"), p(b2, "phi_xx")]
        .iter()
        .filter_map(|n| idx(n))
        .map(|i| {
            let mut a = nalgebra::DVector::zeros(np);
            a[i] = 1.0;
            leak(&a)
        })
        .collect();
    let phi2zz_leak = idx(&p(b2, "phi_zz")).map_or(f64::NAN, |i| {
        let mut a = nalgebra::DVector::zeros(np);
        a[i] = 1.0;
        leak(&a)
    });
    let mut singular_table = Table {
        title: format!(
            "Fig. 3 singular values of J_p^T stacked over {} snapshots (every {} s)",
            snaps.len(),
            num(scenario.file.output.regressor_every_s)
        ),
        header: vec![
            "#".into(),
            "σ".into(),
            "σ/σ_max".into(),
            "right singular vector (largest entries)".into(),
        ],
        rows: Vec::new(),
    };
    for (i, s) in sv.iter().enumerate() {
        let text = if null.contains(&i) {
            "(null space, basis below)".to_string()
        } else {
            let col = vmat.column(i);
            let mut entries: Vec<(usize, f64)> = col.iter().copied().enumerate().collect();
            entries.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
            entries
                .iter()
                .take(4)
                .filter(|(_, x)| x.abs() > 0.05)
                .map(|(k, x)| format!("{} {}", num(*x), names[*k]))
                .collect::<Vec<_>>()
                .join(", ")
        };
        singular_table
            .rows
            .push(vec![(i + 1).to_string(), num(*s), num(s / smax), text]);
    }
    let mut null_rows = Vec::new();
    if let Some(e) = &expected {
        null_rows.push(vec![
            "paper Eq. 22 (inertia): (-1, -1, +1, +1)/2 on (φ1,yy, φ1,zz, φ2,yy, φ2,zz)"
                .to_string(),
            describe(e),
            format!("distance from the null space {}", num(residual)),
        ]);
    }
    for (k, x) in extra.iter().enumerate() {
        null_rows.push(vec![
            format!("further direction {}", k + 1),
            describe(x),
            "in the null space (orthogonal to the first)".into(),
        ]);
    }
    let null_table = Table {
        title: format!("Fig. 3 unidentifiable directions: basis of the {}-dimensional null space of the stacked regressor", null.len()),
        header: vec!["direction".into(), "unit vector in p".into(), "check".into()],
        rows: null_rows,
    };
    // inertia-matrix check at poses of the run
    let (inertia_rank_sv, m_change) = inertia_check(scenario, v, expected.as_ref())?;
    let inertia_table = Table {
        title: "Fig. 3 inertia matrix only through c_φ: singular values of dM/dφ (6 moments) stacked over 15 poses of the run, and max |M(p + s n) - M(p)| along n ∝ (-1, -1, +1, +1) on (φ1,yy, φ1,zz, φ2,yy, φ2,zz), s = 1 kg m² per entry".into(),
        header: vec!["quantity".into(), "value".into()],
        rows: vec![
            vec!["singular values of dM/dφ".into(), list(&inertia_rank_sv)],
            vec!["max |ΔM| along n (15 poses)".into(), num(m_change)],
        ],
    };
    let claim = Claim {
        id: "fig3.identifiability".into(),
        statement: "Identifiability (numerical, Eq. 22): the direction (-1, -1, +1, +1) on (φ1,yy, φ1,zz, φ2,yy, φ2,zz) is unidentifiable (lies in the null space of the stacked regressor), the three c_φ combinations and φ1,xx, φ2,xx are orthogonal to the null space (identifiable), φ2,zz alone is not; M depends on the six moments through rank 5".into(),
        measured: format!(
            "{} singular value(s) ≤ {} σ_max (σ/σ_max: {}); distance of the Eq. 22 direction from the null space {}; null-space components: c_φ {}, φ1,xx/φ2,xx {}, φ2,zz {}; rank of dM/dφ {} (σ = {}); further unidentifiable direction(s) beyond the paper: {}",
            null.len(),
            num(scenario.file.analysis.singular_value_threshold),
            list(&null.iter().map(|&i| sv[i] / smax).collect::<Vec<_>>()),
            num(residual),
            list(&cphi_leaks),
            list(&xx_leaks),
            num(phi2zz_leak),
            inertia_rank_sv.iter().filter(|s| **s > 1e-9 * inertia_rank_sv[0]).count(),
            list(&inertia_rank_sv),
            if extra.is_empty() {
                "none".to_string()
            } else {
                extra.iter().map(|x| format!("({})", describe(x))).collect::<Vec<_>>().join("; ")
            }
        ),
        holds: residual < 1e-6
            && cphi_leaks.iter().chain(&xx_leaks).all(|l| *l < 1e-6)
            && phi2zz_leak > 0.1
            && inertia_rank_sv.iter().filter(|s| **s > 1e-9 * inertia_rank_sv[0]).count() == 5,
    };
    let json = json!({
        "snapshots": snaps.len(),
        "snapshot_period_s": scenario.file.output.regressor_every_s,
        "singular_values": sv,
        "threshold": thresh,
        "null_directions": null_vectors.iter().map(|n| n.iter().copied().collect::<Vec<_>>()).collect::<Vec<_>>(),
        "parameter_names": names,
        "expected_direction_distance_from_null_space": residual,
        "further_null_directions": extra.iter().map(|n| n.iter().copied().collect::<Vec<_>>()).collect::<Vec<_>>(),
        "combinations": combo_json,
        "inertia_dM_dphi_singular_values": inertia_rank_sv,
        "inertia_max_change_along_null": m_change,
    });
    Ok(Identifiability {
        json,
        claim,
        singular_table,
        null_table,
        combination_table,
        inertia_table,
    })
}

/// Singular values of dM/dphi (the 6 moments) over 15 poses of the run, and the largest
/// change of M along `null` (unit vector in p), evaluated with the controller's model.
fn inertia_check(
    scenario: &Scenario,
    v: &View,
    null: Option<&nalgebra::DVector<f64>>,
) -> Result<(Vec<f64>, f64), RunError> {
    let mut plant = scenario.controller_plant.clone();
    let np = plant.np();
    let nq = scenario.nq();
    let moments: Vec<usize> = scenario
        .parameter_names
        .iter()
        .enumerate()
        .filter(|(_, n)| n.ends_with(".phi_xx") || n.ends_with(".phi_yy") || n.ends_with(".phi_zz"))
        .map(|(i, _)| i)
        .collect();
    let poses = 15;
    let len = v.t()?.len();
    let q_cols: Vec<&[f64]> = (1..=nq)
        .map(|j| v.col(&format!("q{j}")))
        .collect::<Result<_, _>>()?;
    let mut rows = DMatrix::zeros(poses * nq * nq, moments.len());
    let mut m0 = DMatrix::zeros(nq, nq);
    let mut m1 = DMatrix::zeros(nq, nq);
    let mut max_change = 0.0f64;
    let p_ref = scenario
        .p_true
        .iter()
        .map(|x| if x.is_finite() { *x } else { 0.0 })
        .collect::<Vec<_>>();
    for k in 0..poses {
        let s = (k + 1) * (len - 1) / (poses + 1);
        let q: Vec<f64> = q_cols.iter().map(|c| c[s]).collect();
        let ctl = |e| out_err("inertia check", e);
        plant.inertia_matrix_at(&q, &p_ref, &mut m0).map_err(ctl)?;
        for (c, &i) in moments.iter().enumerate() {
            let mut p = p_ref.clone();
            p[i] += 1.0;
            plant.inertia_matrix_at(&q, &p, &mut m1).map_err(ctl)?;
            let d = &m1 - &m0;
            for (e, x) in d.iter().enumerate() {
                rows[(k * nq * nq + e, c)] = *x;
            }
        }
        if let Some(n) = null {
            let mut p = p_ref.clone();
            for i in 0..np {
                p[i] += n[i] * 2.0; // |s n| = 2 (unit n times 2): s = 1 per moment entry
            }
            plant.inertia_matrix_at(&q, &p, &mut m1).map_err(ctl)?;
            max_change = max_change.max((&m1 - &m0).amax());
        }
    }
    let (sv, _) = svd(rows)?;
    Ok((sv, max_change))
}

// ---------------------------------------------------------------------------------------
// Fig. 4

struct TorqueMetrics {
    rms_eps: Vec<f64>,
    rms_ub: Vec<f64>,
    chatter: Vec<f64>,
    tv: Vec<f64>,
    share: Vec<f64>,
}

fn torque_metrics(
    scenario: &Scenario,
    v: &View,
    w: [f64; 2],
    cutoff: f64,
) -> Result<TorqueMetrics, RunError> {
    let ce = scenario.control_every;
    let control_rate = scenario.file.timing.control_rate_hz;
    let start = scenario.time_of(ce);
    let mut m = TorqueMetrics {
        rms_eps: rms_per_joint(v, w)?,
        rms_ub: Vec::new(),
        chatter: Vec::new(),
        tv: Vec::new(),
        share: Vec::new(),
    };
    for j in 0..v.nq {
        let ub = v.col(&format!("u_b{}", j + 1))?;
        let samples: Vec<f64> = ub.iter().skip(ce - 1).step_by(ce).copied().collect();
        let s = SampledSignal::uniform(&samples, start, control_rate)?.window(w[0], w[1])?;
        m.rms_ub.push(s.rms()?);
        m.chatter.push(s.high_passed_total_variation_rate(cutoff)?);
        m.tv.push(s.total_variation_rate()?);
        m.share.push(s.variance_share_above(cutoff)?);
    }
    Ok(m)
}

fn fig4(scenario: &Scenario, runs: &[RunOutput]) -> Result<Analysis, RunError> {
    let a = &scenario.file.analysis;
    let find = |pred: fn(&Feedback) -> bool, label: &str| -> Result<usize, RunError> {
        scenario
            .variants
            .iter()
            .position(|x| pred(&x.feedback))
            .ok_or_else(|| {
                out_err(
                    "fig4 analysis",
                    format!("the scenario needs a [[feedback]] of kind {label}"),
                )
            })
    };
    let i_pd = find(|f| matches!(f, Feedback::Pd), "pd")?;
    let i_smc = find(|f| matches!(f, Feedback::SlidingMode { .. }), "smc")?;
    let i_io = find(|f| matches!(f, Feedback::IoRac), "iorac")?;
    let views: Vec<View> = runs.iter().map(|r| view(scenario, r)).collect();
    let nq = scenario.nq();
    let t_end = duration(scenario);
    let mut tables = Vec::new();
    let mut windows_json = Vec::new();
    let mut claims = Vec::new();
    for (wi, w) in a.comparison_windows.iter().enumerate() {
        let w = [w[0], w[1].min(t_end)];
        let m: Vec<TorqueMetrics> = views
            .iter()
            .map(|v| torque_metrics(scenario, v, w, a.chatter_cutoff_hz))
            .collect::<Result<_, _>>()?;
        let mut tbl = Table {
            title: format!(
                "Fig. 4 on [{}, {}] s: per controller and joint (u_b metrics on the {} Hz control samples; chattering = total-variation rate of the part above {} Hz)",
                num(w[0]),
                num(w[1]),
                num(scenario.file.timing.control_rate_hz),
                num(a.chatter_cutoff_hz)
            ),
            header: vec!["quantity".into(), "controller".into(), "joint 1".into(), "joint 2".into(), "joint 3".into(), "joint 4".into()],
            rows: Vec::new(),
        };
        let labels = [
            ("RMS ε (rad)", 0),
            ("RMS u_b (N m)", 1),
            ("chattering: TV rate above cutoff (N m/s)", 2),
            ("raw TV rate of u_b (N m/s)", 3),
            ("variance share of u_b above cutoff", 4),
        ];
        for (label, k) in labels {
            for (ri, r) in runs.iter().enumerate() {
                let vals = match k {
                    0 => &m[ri].rms_eps,
                    1 => &m[ri].rms_ub,
                    2 => &m[ri].chatter,
                    3 => &m[ri].tv,
                    _ => &m[ri].share,
                };
                let mut rowv = vec![label.to_string(), r.name.clone()];
                rowv.extend(vals.iter().map(|x| num(*x)));
                tbl.rows.push(rowv);
            }
        }
        let ratio =
            |x: &[f64], y: &[f64]| -> Vec<f64> { x.iter().zip(y).map(|(a, b)| a / b).collect() };
        let ub_ratio = ratio(&m[i_io].rms_ub, &m[i_pd].rms_ub);
        let smc_pd = ratio(&m[i_smc].chatter, &m[i_pd].chatter);
        let smc_io = ratio(&m[i_smc].chatter, &m[i_io].chatter);
        let raw_smc_pd = ratio(&m[i_smc].tv, &m[i_pd].tv);
        let raw_smc_io = ratio(&m[i_smc].tv, &m[i_io].tv);
        let eps_io_pd = ratio(&m[i_io].rms_eps, &m[i_pd].rms_eps);
        let eps_smc_pd = ratio(&m[i_smc].rms_eps, &m[i_pd].rms_eps);
        let spread: Vec<f64> = (0..nq)
            .map(|j| {
                let e: Vec<f64> = m.iter().map(|x| x.rms_eps[j]).collect();
                e.iter().cloned().fold(f64::MIN, f64::max)
                    / e.iter().cloned().fold(f64::MAX, f64::min)
            })
            .collect();
        for (label, vals) in [
            ("ratio RMS u_b IO-RAC/PD", &ub_ratio),
            ("ratio chattering SMC/PD", &smc_pd),
            ("ratio chattering SMC/IO-RAC", &smc_io),
            ("ratio raw TV SMC/PD", &raw_smc_pd),
            ("ratio raw TV SMC/IO-RAC", &raw_smc_io),
            ("ratio RMS ε IO-RAC/PD", &eps_io_pd),
            ("ratio RMS ε SMC/PD", &eps_smc_pd),
            ("max/min RMS ε over the three", &spread),
        ] {
            let mut rowv = vec![label.to_string(), "-".into()];
            rowv.extend(vals.iter().map(|x| num(*x)));
            tbl.rows.push(rowv);
        }
        tables.push(tbl);
        let per_run: Vec<Value> = runs
            .iter()
            .zip(&m)
            .map(|(r, x)| {
                json!({
                    "controller": r.name,
                    "rms_eps_rad": x.rms_eps,
                    "rms_u_b_Nm": x.rms_ub,
                    "chattering_tv_rate_above_cutoff_Nm_per_s": x.chatter,
                    "tv_rate_Nm_per_s": x.tv,
                    "variance_share_above_cutoff": x.share,
                })
            })
            .collect();
        windows_json.push(json!({
            "window_s": w,
            "controllers": per_run,
            "ratios": {
                "rms_u_b_iorac_over_pd": ub_ratio,
                "chattering_smc_over_pd": smc_pd,
                "chattering_smc_over_iorac": smc_io,
                "raw_tv_smc_over_pd": raw_smc_pd,
                "raw_tv_smc_over_iorac": raw_smc_io,
                "rms_eps_iorac_over_pd": eps_io_pd,
                "rms_eps_smc_over_pd": eps_smc_pd,
                "rms_eps_max_over_min": spread,
            }
        }));
        let wtxt = format!("[{}, {}] s", num(w[0]), num(w[1]));
        let suffix = if wi == 0 {
            String::new()
        } else {
            format!("@{}-{}", num(w[0]), num(w[1]))
        };
        claims.push(Claim {
            id: format!("fig4.smc_chatters{suffix}"),
            statement: format!(
                "SMC's feedback chatters, PD's and IO-RAC's much less: on {wtxt} the total-variation rate of u_b above {} Hz of SMC is ≥ {}× PD's and ≥ {}× IO-RAC's on every joint",
                num(a.chatter_cutoff_hz),
                num(a.chatter_ratio),
                num(a.chatter_ratio)
            ),
            measured: format!("SMC/PD {}, SMC/IO-RAC {} (raw TV, unfiltered: SMC/PD {}, SMC/IO-RAC {})", list(&smc_pd), list(&smc_io), list(&raw_smc_pd), list(&raw_smc_io)),
            holds: smc_pd.iter().chain(&smc_io).all(|r| *r >= a.chatter_ratio),
        });
        let pattern_ok = (0..nq).all(|j| {
            if j % 2 == 0 {
                ub_ratio[j] > 1.0
            } else {
                ub_ratio[j] < 1.0
            }
        });
        claims.push(Claim {
            id: format!("fig4.iorac_effort_pattern{suffix}"),
            statement: format!("On {wtxt}, compared with PD, IO-RAC uses larger feedback on joints 1 and 3 and smaller on joints 2 and 4 (RMS u_b ratio IO-RAC/PD > 1 on 1, 3 and < 1 on 2, 4)"),
            measured: format!("RMS u_b IO-RAC/PD = {}", list(&ub_ratio)),
            holds: pattern_ok,
        });
        let (lo, hi) = (a.error_ratio_range[0], a.error_ratio_range[1]);
        claims.push(Claim {
            id: format!("fig4.similar_tracking{suffix}"),
            statement: format!(
                "The three give similar tracking errors on {wtxt}: RMS ε IO-RAC/PD in [{}, {}] on every joint and max/min over the three ≤ {}",
                num(lo),
                num(hi),
                num(a.error_spread)
            ),
            measured: format!("IO-RAC/PD {}, SMC/PD {}, max/min {}", list(&eps_io_pd), list(&eps_smc_pd), list(&spread)),
            holds: eps_io_pd.iter().all(|r| *r >= lo && *r <= hi) && spread.iter().all(|s| *s <= a.error_spread),
        });
    }
    // final parameter errors
    let mut final_rows = Vec::new();
    let mut finals = Vec::new();
    for (r, v) in runs.iter().zip(&views) {
        let errs: Vec<f64> = scenario
            .parameter_names
            .iter()
            .map(|n| param_error(v, scenario, n).map(|e| *e.last().unwrap_or(&f64::NAN)))
            .collect::<Result<_, _>>()?;
        let mut rowv = vec![r.name.clone()];
        rowv.extend(errs.iter().map(|x| num(*x)));
        final_rows.push(rowv);
        finals.push(json!({"controller": r.name, "p_error": errs}));
    }
    let mut header = vec!["controller".to_string()];
    header.extend(scenario.parameter_names.iter().cloned());
    tables.push(Table {
        title: format!(
            "Fig. 4 final parameter errors p̂ - p at t = {} s",
            num(t_end)
        ),
        header,
        rows: final_rows,
    });
    let merit = json!({
        "windows": windows_json,
        "parameter_names": scenario.parameter_names,
        "final_parameter_errors": finals,
    });
    // figure: row 1 eps, row 2 u_b, plotted window
    let w = a
        .comparison_windows
        .first()
        .copied()
        .unwrap_or([120.0, 150.0]);
    let w = [w[0], w[1].min(t_end)];
    let order = [i_pd, i_smc, i_io];
    let labels = ["PD", "SMC", "IO-RAC"];
    let mut figure =
        Figure::new(2, 4)?.with_title(format!("{}: {}", scenario.file.name, fig_title(scenario)));
    let eps_y = [
        [-0.1, 0.1],
        [-0.125, 0.125],
        [-0.125, 0.125],
        [-0.125, 0.125],
    ];
    let ub_y = [[-3.0, 2.0], [-2.0, 1.0], [-4.0, 2.0], [-2.0, 1.0]];
    for (j, y) in eps_y.iter().enumerate().take(nq) {
        let mut p = Panel::new(format!("({}) ε{}", (b'a' + j as u8) as char, j + 1))
            .with_x_label("t (s)")
            .with_y_label("ε (rad)")
            .with_x_range(w[0], w[1])
            .with_y_range(y[0], y[1]);
        for (&i, l) in order.iter().zip(labels) {
            p.add_line(l, views[i].t()?, &views[i].eps(j)?)?;
        }
        figure.add_panel(p)?;
    }
    for (j, y) in ub_y.iter().enumerate().take(nq) {
        let mut p = Panel::new(format!("({}) u_b{}", (b'e' + j as u8) as char, j + 1))
            .with_x_label("t (s)")
            .with_y_label("u_b (N m)")
            .with_x_range(w[0], w[1])
            .with_y_range(y[0], y[1]);
        for (&i, l) in order.iter().zip(labels) {
            p.add_line(l, views[i].t()?, views[i].col(&format!("u_b{}", j + 1))?)?;
        }
        figure.add_panel(p)?;
    }
    Ok(Analysis {
        merit,
        claims,
        tables,
        figures: vec![FigureOut {
            stem: scenario.file.name.clone(),
            figure,
            size: (2400, 1100),
        }],
    })
}

// ---------------------------------------------------------------------------------------
// Generic

fn generic(scenario: &Scenario, runs: &[RunOutput]) -> Result<Analysis, RunError> {
    let t_end = duration(scenario);
    let w = [0.0, t_end];
    let mut merit_runs = Vec::new();
    let mut tbl = Table {
        title: format!("RMS tracking error over [0, {}] s (rad)", num(t_end)),
        header: {
            let mut h = vec!["controller".to_string()];
            h.extend((1..=scenario.nq()).map(|j| format!("joint {j}")));
            h
        },
        rows: Vec::new(),
    };
    let mut figures = Vec::new();
    for r in runs {
        let v = view(scenario, r);
        let rms = rms_per_joint(&v, w)?;
        tbl.rows.push(row(r.name.clone(), &rms));
        merit_runs.push(json!({"controller": r.name, "rms_eps_rad": rms}));
        let nq = scenario.nq();
        let mut figure = Figure::new(nq.div_ceil(2) + 1, 2)?
            .with_title(format!("{} ({})", scenario.file.name, r.name));
        tracking_panels(&v, scenario, w, &mut figure)?;
        figure.add_panel(error_panel(&v, "tracking errors", w, None)?)?;
        figures.push(FigureOut {
            stem: if runs.len() == 1 {
                scenario.file.name.clone()
            } else {
                format!("{}_{}", scenario.file.name, r.name)
            },
            figure,
            size: (1600, 400 * (nq.div_ceil(2) as u32 + 1)),
        });
    }
    Ok(Analysis {
        merit: json!({"runs": merit_runs}),
        claims: Vec::new(),
        tables: vec![tbl],
        figures,
    })
}
