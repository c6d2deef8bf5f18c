//! Shared pieces of the case-study analyses: the paper body's centre of mass from its load
//! tetrahedron (paper Eq. 21), parameter-error series, and the errors of the analyses.

use iorac_control::ParameterBlock;
use iorac_dynamics::{forward_kinematics, frame_pose, Data};
use iorac_sim::analysis::RunView;
use iorac_sim::error::SimError;
use iorac_sim::scenario::RunDescription;
use nalgebra::Vector3;

/// An analysis that cannot be computed from the runs it was given.
#[derive(Debug, thiserror::Error)]
pub enum AnalysisError {
    /// A building block of the engine failed (a missing column, an empty window, ...).
    #[error("{analysis}: {source}")]
    Sim {
        /// The analysis.
        analysis: &'static str,
        /// The engine's error.
        #[source]
        source: SimError,
    },
    /// The scenario does not have what the analysis needs.
    #[error("{analysis}: {message}")]
    Scenario {
        /// The analysis.
        analysis: &'static str,
        /// What is missing.
        message: String,
    },
}

/// `Result` of the analyses.
pub type Result<T> = std::result::Result<T, AnalysisError>;

/// Attaches the analysis name to engine errors.
pub trait Context<T> {
    /// The result with `analysis` named in its error.
    fn within(self, analysis: &'static str) -> Result<T>;
}

impl<T> Context<T> for std::result::Result<T, SimError> {
    fn within(self, analysis: &'static str) -> Result<T> {
        self.map_err(|source| AnalysisError::Sim { analysis, source })
    }
}

/// A paper body of the controller's model: its parameters' offset in p and its vertices in
/// the carrying body's frame.
#[derive(Clone, Debug)]
pub struct PaperBodyInfo {
    /// Block name.
    pub name: String,
    /// Offset of its 7 parameters `[m, phi_xx, phi_yy, phi_zz, c1, c2, c3]` in p.
    pub offset: usize,
    /// Tetrahedron vertices in the carrying body's frame (m).
    pub vertices: [Vector3<f64>; 4],
}

/// The paper-body blocks of the controller's model, in block order.
pub fn paper_bodies(d: &RunDescription, analysis: &'static str) -> Result<Vec<PaperBodyInfo>> {
    let model = &d.controller.model;
    let mut data = Data::new(model);
    let fail = |e: iorac_dynamics::DynamicsError| AnalysisError::Scenario {
        analysis,
        message: format!("tetrahedron vertices: {e}"),
    };
    forward_kinematics(model, &mut data, &vec![0.0; model.nq()]).map_err(fail)?;
    let mut out = Vec::new();
    let mut offset = 0;
    for b in &d.controller.blocks {
        if let ParameterBlock::PaperBody {
            name,
            body,
            vertices,
        } = b
        {
            let pose = *data
                .body_pose(*body)
                .ok_or_else(|| AnalysisError::Scenario {
                    analysis,
                    message: format!("body {body} has no pose"),
                })?;
            let mut x = [Vector3::zeros(); 4];
            for (j, &f) in vertices.iter().enumerate() {
                let fp = frame_pose(model, &data, f).map_err(fail)?;
                x[j] = pose.rotation.transpose() * (fp.translation - pose.translation);
            }
            out.push(PaperBodyInfo {
                name: name.clone(),
                offset,
                vertices: x,
            });
        }
        offset += b.len();
    }
    Ok(out)
}

/// Centre of mass of a paper body from its 7 parameters (paper Eq. 21:
/// `sum_j c_j x_j / m`, `c_4 = m - c_1 - c_2 - c_3`; NaN for zero mass).
pub fn paper_body_com(vertices: &[Vector3<f64>; 4], p: &[f64]) -> Vector3<f64> {
    let c = [p[4], p[5], p[6], p[0] - p[4] - p[5] - p[6]];
    let mut s = Vector3::zeros();
    for j in 0..4 {
        s += vertices[j] * c[j];
    }
    s / p[0]
}

/// Time series of the COM error of a paper body (3 components), per sample.
pub fn com_error(v: &RunView, info: &PaperBodyInfo, p_true: &[f64]) -> Result<[Vec<f64>; 3]> {
    let names = ["m", "phi_xx", "phi_yy", "phi_zz", "c1", "c2", "c3"];
    let cols: Vec<std::borrow::Cow<[f64]>> = names
        .iter()
        .map(|n| v.p_hat(&format!("{}.{n}", info.name)))
        .collect::<std::result::Result<_, _>>()
        .within("COM error")?;
    let d_true = paper_body_com(&info.vertices, &p_true[info.offset..info.offset + 7]);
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
        let d = paper_body_com(&info.vertices, &p) - d_true;
        for i in 0..3 {
            out[i].push(d[i]);
        }
    }
    Ok(out)
}

/// The true value of parameter `name` (NaN if not given).
pub fn p_true_of(d: &RunDescription, name: &str) -> f64 {
    let c = &d.controller;
    c.parameter_names
        .iter()
        .position(|n| n == name)
        .map_or(f64::NAN, |i| c.p_true[i])
}

/// `p̂ - p` of parameter `name`, per sample; an error if the scenario gives no p for it.
pub fn parameter_error(v: &RunView, name: &str, analysis: &'static str) -> Result<Vec<f64>> {
    let truth = p_true_of(v.description, name);
    if !truth.is_finite() {
        return Err(AnalysisError::Scenario {
            analysis,
            message: format!("parameter '{name}' has no p_true in the scenario"),
        });
    }
    Ok(v.p_hat(name)
        .within(analysis)?
        .iter()
        .map(|p| p - truth)
        .collect())
}

/// RMS ε per controlled coordinate on a window.
pub fn rms_per_coordinate(v: &RunView, w: [f64; 2]) -> Result<Vec<f64>> {
    (0..v.description.controller.n_controlled())
        .map(|k| {
            let e = v.eps(k)?;
            v.signal(&e)?.window(w[0], w[1])?.rms()
        })
        .collect::<std::result::Result<_, _>>()
        .within("tracking")
}

/// The end time of a run (s).
pub fn end_time(d: &RunDescription) -> f64 {
    d.timing.time_of(d.timing.samples)
}
