//! Scenario files: the TOML description of one closed-loop experiment (experiments §0-1,
//! spec arm4d.md §5-7): plant and controller models, uncertain-parameter blocks (paper
//! Eqs. 20-21), gains (Eqs. 14-15, Table I), feedback variants, timing, initial state,
//! reference and disturbance signals (est. §3), and the analysis settings of the report.
//!
//! Every table rejects unknown keys; every error names the file and the key or entry.
//! Paths are relative to the scenario file's directory.
//!
//! # Schema
//!
//! ```toml
//! name = "fig2"                       # used in output names
//! description = "..."                 # optional
//! experiment = "arm4d_fig2"           # "arm4d_fig2" | "arm4d_fig3" | "arm4d_fig4" | "generic"
//! seed = 1                            # optional: overrides the seeds of seeded signals
//!                                     # (reference <- seed, disturbance <- seed + 1)
//!
//! [models]
//! plant = "../models/arm4d/plant.toml"            # the true system (TOML model or .urdf)
//! controller = "../models/arm4d/controller_body2.toml"   # the controller's known part
//!
//! [timing]
//! sim_rate_hz = 500.0                 # RK4 step h = 1/sim_rate_hz
//! control_rate_hz = 250.0             # must divide sim_rate_hz
//! duration_s = 300.0                  # samples t = 0, h, ..., duration_s
//!
//! [initial]
//! q = [0.5235987755982988, -1.0471975511965976, -0.7853981633974483, 1.0471975511965976]
//! qdot = [0.0, 0.0, 0.0, 0.0]
//!
//! [[blocks]]                          # uncertain parameters, p = blocks in this order
//! kind = "paper_body"                 # | "joint_damping" | "rigid_body" | "bmflc"
//! name = "body2"
//! body = "forearm"                    # controller-model body carrying the parameters
//! vertices = ["v1", "v2", "v3", "v4"] # tetrahedron vertex frames (paper_body only)
//! p_true = [4.5045, 0.872, 0.180, 1.031, -0.2397, 1.6556, 0.6495]  # optional
//! p_hat0 = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]   # optional, default zeros
//! adapt = true                        # or one bool per parameter; default true
//!
//! [controller]
//! factorisation = "christoffel"       # | "body_jacobian" | "reference" (authors' form)
//! fd_step = 0.002                     # "reference" only; default 1/sim_rate_hz
//! input_jacobian = 1.0                # J_u (default identity)
//! k1 = 4.0                            # matrices: number (times I), list (diagonal)
//! k2 = 0.25                           #   or list of rows (full)
//! k3 = 2.0
//! c1 = 4.0
//! c2 = 2.0                            # optional, default 2 (cost only)
//! jw = 1.0                            # J_w
//! gamma_inv = [2.0, 0.2, 0.2, 0.2, 2.0, 2.0, 2.0]   # Gamma^-1 over all of p
//!
//! [[feedback]]                        # one closed-loop run per entry; default one "iorac"
//! name = "iorac"
//! kind = "iorac"                      # | "pd" | "smc"
//! switching_gain = [1.0, 0.5, 1.0, 0.5]   # smc only (K_S)
//! sharpness = 100.0                   # smc only (c_S), delta(z) = tanh(c_S z / 2)
//!
//! [reference]                         # a signals::SignalConfig (r, rdot, rddot)
//! frequencies = { kind = "linspace", lo_hz = 0.2, hi_hz = 0.4, n = 10 }
//! amplitudes = { kind = "seeded", dims = 4, base = 0.4, seed = 1 }
//! scale = [1.0, 1.0, 0.5, 1.0]
//! offset = [0.5235987755982988, -1.0471975511965976, -0.7853981633974483, 1.0471975511965976]
//!
//! [disturbance]                       # optional SignalConfig; torque added to u at every
//! frequencies = { kind = "linspace", lo_hz = 4.0, hi_hz = 8.94427190999916, n = 20 }
//! amplitudes = { kind = "seeded", dims = 4, base = 1.0, seed = 2 }
//! scale = [3.0, 1.0, 3.0, 1.0]        # per-joint scale: w = diag(scale) f_w(t_n)
//!
//! [output]                            # optional
//! csv_stride = 1                      # write every k-th sample to timeseries.csv
//! regressor_every_s = 0.1             # J_p snapshots for the identifiability table
//!
//! [analysis]                          # optional; every key has the spec's default
//! ```
//!
//! See [`AnalysisSection`] for the analysis keys.

// `ScenarioError` is returned once per scenario load (never in a loop), so its size does
// not matter; its variants hold the sources by value for simple construction.
#![allow(clippy::result_large_err)]

use std::path::{Path, PathBuf};

use iorac_control::{
    blocks_from_entries, ControlError, Controller, CoriolisMode, Feedback, Gains, PlantModel,
    TreePlant,
};
use iorac_dynamics::model_file::UncertainEntry;
use iorac_dynamics::{DynamicsError, Factorisation, Model};
use nalgebra::{DMatrix, DVector};
use serde::de::{self, Deserializer, SeqAccess, Visitor};
use serde::{Deserialize, Serialize};

use crate::error::SimError;
use crate::signals::{AmplitudeConfig, MultiSine, SignalConfig};

/// What went wrong while reading or checking a scenario: always names the file and the key.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The file cannot be read.
    #[error("{path}: cannot read the scenario file: {source}")]
    Read {
        /// The scenario file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The TOML text is malformed, has an unknown key or a value of the wrong type.
    #[error("{location}: {message}")]
    Parse {
        /// File and line.
        location: String,
        /// The parser's message (names the key).
        message: String,
    },
    /// A value is out of range or inconsistent with the models.
    #[error("{path}: {key}: {message}")]
    Invalid {
        /// The scenario file.
        path: PathBuf,
        /// The key (e.g. `initial.q[2]`, `controller.c1`, `blocks[0] 'body2'`).
        key: String,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// A model file is missing or invalid.
    #[error("{path}: {key}: {source}")]
    Model {
        /// The scenario file.
        path: PathBuf,
        /// `models.plant` or `models.controller`.
        key: String,
        /// The dynamics crate's error (names the model file).
        #[source]
        source: DynamicsError,
    },
    /// The controller rejected the gains, blocks or model.
    #[error("{path}: {key}: {source}")]
    Control {
        /// The scenario file.
        path: PathBuf,
        /// The section.
        key: String,
        /// The control crate's error.
        #[source]
        source: ControlError,
    },
    /// A signal description is invalid.
    #[error("{path}: {key}: {source}")]
    Signal {
        /// The scenario file.
        path: PathBuf,
        /// `reference` or `disturbance`.
        key: String,
        /// The signal error.
        #[source]
        source: SimError,
    },
}

/// Which figures of merit, claims and plots the report computes for a scenario.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ExperimentKind {
    /// Arm4D Fig. 2: one uncertain paper body (body 2), no disturbance (experiments §1.1).
    Arm4dFig2,
    /// Arm4D Fig. 3: two uncertain paper bodies [body 1, body 2] (experiments §1.2).
    Arm4dFig3,
    /// Arm4D Fig. 4: disturbance, feedback variants pd, smc, iorac (experiments §1.3).
    Arm4dFig4,
    /// Tracking plots and RMS errors only.
    Generic,
}

/// `[models]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelsSection {
    /// The true system simulated (TOML model description, or a `.urdf`).
    pub plant: String,
    /// The controller's model: the known part, with the uncertain bodies' own inertia.
    pub controller: String,
}

/// `[timing]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimingSection {
    /// Plant (RK4) sample rate (Hz); 500 in the paper.
    pub sim_rate_hz: f64,
    /// Controller rate (Hz); 250 in the paper. `sim_rate_hz / control_rate_hz` must be an
    /// integer k >= 1: the controller runs at the 1-based samples n = k, 2k, ...
    pub control_rate_hz: f64,
    /// Simulated span (s); samples at t = 0, h, ..., duration_s.
    pub duration_s: f64,
}

/// `[initial]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialSection {
    /// Joint angles q(0) (rad).
    pub q: Vec<f64>,
    /// Joint rates qdot(0) (rad/s).
    pub qdot: Vec<f64>,
}

/// Which parameters of a block adapt.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum AdaptSpec {
    /// All or none.
    All(bool),
    /// One flag per parameter.
    Each(Vec<bool>),
}

/// One `[[blocks]]` entry: an uncertain-parameter block of the controller model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum BlockSection {
    /// The paper's body (Eqs. 20-21), parameters `[m, phi_xx, phi_yy, phi_zz, c1, c2, c3]`.
    PaperBody {
        /// Block name (prefix of the parameter names).
        name: String,
        /// Controller-model body carrying the parameters.
        body: String,
        /// The four tetrahedron vertex frames.
        vertices: [String; 4],
        /// True values (for error plots).
        p_true: Option<Vec<f64>>,
        /// Initial estimates (default zeros).
        p_hat0: Option<Vec<f64>>,
        /// Which parameters adapt (default all).
        adapt: Option<AdaptSpec>,
    },
    /// Viscous damping of some joints.
    JointDamping {
        /// Block name.
        name: String,
        /// Joint names.
        joints: Vec<String>,
        /// True values.
        p_true: Option<Vec<f64>>,
        /// Initial estimates.
        p_hat0: Option<Vec<f64>>,
        /// Which parameters adapt.
        adapt: Option<AdaptSpec>,
    },
    /// The ten standard inertial parameters of a body.
    RigidBody {
        /// Block name.
        name: String,
        /// Controller-model body.
        body: String,
        /// True values.
        p_true: Option<Vec<f64>>,
        /// Initial estimates.
        p_hat0: Option<Vec<f64>>,
        /// Which parameters adapt.
        adapt: Option<AdaptSpec>,
    },
    /// A band-limited multi-frequency Fourier linear combiner on some joints.
    Bmflc {
        /// Block name.
        name: String,
        /// Joint names (channels).
        joints: Vec<String>,
        /// Frequencies (Hz).
        frequencies_hz: Vec<f64>,
        /// Regressor `[sin(w t); cos(w t)]` (true) or the reference's t = 0 defect (false).
        #[serde(default = "default_true")]
        time_in_regressor: bool,
        /// True values.
        p_true: Option<Vec<f64>>,
        /// Initial estimates.
        p_hat0: Option<Vec<f64>>,
        /// Which parameters adapt.
        adapt: Option<AdaptSpec>,
    },
}

fn default_true() -> bool {
    true
}

impl BlockSection {
    /// The model-file description of this block (resolved by
    /// [`iorac_control::blocks_from_entries`], like a model's `[[uncertain]]` entries).
    fn entry(&self) -> UncertainEntry {
        let mut e = UncertainEntry {
            kind: String::new(),
            name: self.name().to_string(),
            body: None,
            vertices: None,
            joints: None,
            frequencies_hz: None,
            nominal: None,
        };
        match self {
            Self::PaperBody { body, vertices, .. } => {
                e.kind = "paper_body".into();
                e.body = Some(body.clone());
                e.vertices = Some(vertices.to_vec());
            }
            Self::RigidBody { body, .. } => {
                e.kind = "rigid_body".into();
                e.body = Some(body.clone());
            }
            Self::JointDamping { joints, .. } => {
                e.kind = "joint_damping".into();
                e.joints = Some(joints.clone());
            }
            Self::Bmflc {
                joints,
                frequencies_hz,
                ..
            } => {
                e.kind = "bmflc".into();
                e.joints = Some(joints.clone());
                e.frequencies_hz = Some(frequencies_hz.clone());
            }
        }
        e
    }

    fn name(&self) -> &str {
        match self {
            Self::PaperBody { name, .. }
            | Self::JointDamping { name, .. }
            | Self::RigidBody { name, .. }
            | Self::Bmflc { name, .. } => name,
        }
    }
    fn values(&self) -> (&Option<Vec<f64>>, &Option<Vec<f64>>, &Option<AdaptSpec>) {
        match self {
            Self::PaperBody {
                p_true,
                p_hat0,
                adapt,
                ..
            }
            | Self::JointDamping {
                p_true,
                p_hat0,
                adapt,
                ..
            }
            | Self::RigidBody {
                p_true,
                p_hat0,
                adapt,
                ..
            }
            | Self::Bmflc {
                p_true,
                p_hat0,
                adapt,
                ..
            } => (p_true, p_hat0, adapt),
        }
    }
}

/// The Coriolis factorisation of the controller (`controller.factorisation`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FactorisationSpec {
    /// Christoffel-consistent, skew `Mdot - 2C` (default).
    #[default]
    Christoffel,
    /// Body-Jacobian factorisation, also skew.
    BodyJacobian,
    /// The authors' forward-difference form (spec arm4d.md 4.4-4.5).
    Reference,
}

/// A matrix in a scenario: a number `s` (`s I`), a list (diagonal) or a list of rows.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum MatrixSpec {
    /// `s I`.
    Scalar(f64),
    /// `diag(d)`.
    Diagonal(Vec<f64>),
    /// Rows.
    Full(Vec<Vec<f64>>),
}

impl<'de> Deserialize<'de> for MatrixSpec {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct MatrixVisitor;
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Entry {
            Number(f64),
            Row(Vec<f64>),
        }
        impl<'de> Visitor<'de> for MatrixVisitor {
            type Value = MatrixSpec;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number (times the identity), a list of numbers (the diagonal) or a list of rows")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<MatrixSpec, E> {
                Ok(MatrixSpec::Scalar(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<MatrixSpec, E> {
                Ok(MatrixSpec::Scalar(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<MatrixSpec, E> {
                Ok(MatrixSpec::Scalar(v as f64))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<MatrixSpec, A::Error> {
                let mut numbers = Vec::new();
                let mut rows = Vec::new();
                while let Some(e) = seq.next_element::<Entry>()? {
                    match e {
                        Entry::Number(x) => numbers.push(x),
                        Entry::Row(r) => rows.push(r),
                    }
                }
                match (numbers.is_empty(), rows.is_empty()) {
                    (_, true) => Ok(MatrixSpec::Diagonal(numbers)),
                    (true, false) => Ok(MatrixSpec::Full(rows)),
                    (false, false) => Err(de::Error::custom(
                        "a matrix is either a list of numbers (the diagonal) or a list of rows, not a mix",
                    )),
                }
            }
        }
        deserializer.deserialize_any(MatrixVisitor)
    }
}

impl MatrixSpec {
    /// The matrix with `cols` columns (square unless given as full rows).
    pub fn to_matrix(&self, cols: usize) -> Result<DMatrix<f64>, String> {
        let m = match self {
            MatrixSpec::Scalar(s) => DMatrix::from_diagonal_element(cols, cols, *s),
            MatrixSpec::Diagonal(d) => {
                if d.len() != cols {
                    return Err(format!(
                        "the diagonal has {} entries, expected {cols}",
                        d.len()
                    ));
                }
                DMatrix::from_diagonal(&DVector::from_column_slice(d))
            }
            MatrixSpec::Full(rows) => {
                if rows.is_empty() {
                    return Err("the matrix has no rows".into());
                }
                if let Some((i, r)) = rows.iter().enumerate().find(|(_, r)| r.len() != cols) {
                    return Err(format!("row {i} has {} entries, expected {cols}", r.len()));
                }
                DMatrix::from_fn(rows.len(), cols, |i, j| rows[i][j])
            }
        };
        if let Some(x) = m.iter().find(|x| !x.is_finite()) {
            return Err(format!("holds {x}; all entries must be finite"));
        }
        Ok(m)
    }
}

/// `[controller]`: gains and the factorisation shared by every feedback variant.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSection {
    /// Coriolis factorisation of the compensation and of `J_p`.
    #[serde(default)]
    pub factorisation: FactorisationSpec,
    /// Forward-difference step of the `reference` factorisation (s); default `1/sim_rate_hz`.
    pub fd_step: Option<f64>,
    /// `J_u` (default identity).
    pub input_jacobian: Option<MatrixSpec>,
    /// K1 (1/s).
    pub k1: MatrixSpec,
    /// K2 (N m s/rad).
    pub k2: MatrixSpec,
    /// K3.
    pub k3: MatrixSpec,
    /// c1 >= 2.
    pub c1: f64,
    /// c2 in (0, 2]; default 2.
    pub c2: Option<f64>,
    /// J_w.
    pub jw: MatrixSpec,
    /// Gamma^-1 over all parameters (block order).
    pub gamma_inv: MatrixSpec,
}

/// The kind of a feedback variant.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FeedbackKind {
    /// `u_b = -c1 (J_w^T J_w + K2) xi` (Eq. 15c).
    Iorac,
    /// `u_b = -4 c1 K2 xi`.
    Pd,
    /// `u_b = -c1 K2 xi - K_S tanh(c_S xi / 2)`.
    Smc,
}

/// One `[[feedback]]` entry.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FeedbackSection {
    /// Run name (column prefix in the CSV, legend in plots).
    pub name: String,
    /// The feedback law.
    pub kind: FeedbackKind,
    /// SMC switching gains K_S (one per joint).
    pub switching_gain: Option<Vec<f64>>,
    /// SMC sharpness c_S.
    pub sharpness: Option<f64>,
}

/// `[output]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSection {
    /// Write every k-th sample to the CSV (default 1: every 500 Hz sample).
    #[serde(default = "default_stride")]
    pub csv_stride: usize,
    /// Period of the `J_p` snapshots kept for the identifiability analysis (s); default
    /// 0.1; 0 disables them.
    #[serde(default = "default_regressor_every")]
    pub regressor_every_s: f64,
}

fn default_stride() -> usize {
    1
}
fn default_regressor_every() -> f64 {
    0.1
}

impl Default for OutputSection {
    fn default() -> Self {
        Self {
            csv_stride: 1,
            regressor_every_s: 0.1,
        }
    }
}

/// `[analysis]`: windows and thresholds of the figures of merit and claims (defaults: the
/// values of experiments.md §1 and of the issue's acceptance criteria).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AnalysisSection {
    /// Fig. 2: early and late RMS windows (s).
    #[serde(default = "default_fig2_windows")]
    pub error_windows: Vec<[f64; 2]>,
    /// Fig. 2: max |eps| is reported after this time (s).
    #[serde(default = "default_settle")]
    pub settle_after_s: f64,
    /// Fig. 2: relative mass tolerance (0.05 = 5 %).
    #[serde(default = "default_mass_tolerance")]
    pub mass_tolerance: f64,
    /// Fig. 2: the mass error must be inside the tolerance by this time (s).
    #[serde(default = "default_mass_deadline")]
    pub mass_deadline_s: f64,
    /// Times at which parameter errors are tabulated (s).
    #[serde(default = "default_sample_times")]
    pub sample_times_s: Vec<f64>,
    /// Fig. 3: |c_phi error| must end below this fraction of |c_phi| ...
    #[serde(default = "default_cphi_tolerance")]
    pub c_phi_tolerance: f64,
    /// ... while |phi2_zz error| stays above this fraction of phi2_zz.
    #[serde(default = "default_stall_fraction")]
    pub phi_zz_stall_fraction: f64,
    /// Relative threshold under which a singular value counts as zero (times the largest).
    #[serde(default = "default_sv_threshold")]
    pub singular_value_threshold: f64,
    /// Fig. 4: the plotted window and the long window (s).
    #[serde(default = "default_fig4_windows")]
    pub comparison_windows: Vec<[f64; 2]>,
    /// Fig. 4: cutoff of the chattering measure (Hz).
    #[serde(default = "default_cutoff")]
    pub chatter_cutoff_hz: f64,
    /// Fig. 4: SMC's chattering must be at least this multiple of PD's and IO-RAC's.
    #[serde(default = "default_chatter_ratio")]
    pub chatter_ratio: f64,
    /// Fig. 4: allowed range of RMS eps(IO-RAC)/RMS eps(PD).
    #[serde(default = "default_error_ratio_range")]
    pub error_ratio_range: [f64; 2],
    /// Fig. 4: max/min RMS eps over the three controllers must not exceed this.
    #[serde(default = "default_spread")]
    pub error_spread: f64,
}

fn default_fig2_windows() -> Vec<[f64; 2]> {
    vec![[0.0, 60.0], [60.0, 300.0]]
}
fn default_settle() -> f64 {
    30.0
}
fn default_mass_tolerance() -> f64 {
    0.05
}
fn default_mass_deadline() -> f64 {
    60.0
}
fn default_sample_times() -> Vec<f64> {
    vec![10.0, 30.0, 60.0, 100.0, 300.0]
}
fn default_cphi_tolerance() -> f64 {
    0.05
}
fn default_stall_fraction() -> f64 {
    0.1
}
fn default_sv_threshold() -> f64 {
    1e-9
}
fn default_fig4_windows() -> Vec<[f64; 2]> {
    vec![[120.0, 150.0], [120.0, 240.0]]
}
fn default_cutoff() -> f64 {
    20.0
}
fn default_chatter_ratio() -> f64 {
    10.0
}
fn default_error_ratio_range() -> [f64; 2] {
    [0.67, 1.5]
}
fn default_spread() -> f64 {
    3.0
}

impl Default for AnalysisSection {
    fn default() -> Self {
        Self {
            error_windows: default_fig2_windows(),
            settle_after_s: default_settle(),
            mass_tolerance: default_mass_tolerance(),
            mass_deadline_s: default_mass_deadline(),
            sample_times_s: default_sample_times(),
            c_phi_tolerance: default_cphi_tolerance(),
            phi_zz_stall_fraction: default_stall_fraction(),
            singular_value_threshold: default_sv_threshold(),
            comparison_windows: default_fig4_windows(),
            chatter_cutoff_hz: default_cutoff(),
            chatter_ratio: default_chatter_ratio(),
            error_ratio_range: default_error_ratio_range(),
            error_spread: default_spread(),
        }
    }
}

/// The TOML document of a scenario, as written (see the module documentation).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// Scenario name.
    pub name: String,
    /// Free text.
    pub description: Option<String>,
    /// Which analysis the report runs.
    pub experiment: ExperimentKind,
    /// Seed override for seeded signals (reference <- seed, disturbance <- seed + 1).
    pub seed: Option<u64>,
    /// Model files.
    pub models: ModelsSection,
    /// Rates and span.
    pub timing: TimingSection,
    /// Initial state.
    pub initial: InitialSection,
    /// Uncertain-parameter blocks.
    #[serde(default)]
    pub blocks: Vec<BlockSection>,
    /// Gains.
    pub controller: ControllerSection,
    /// Feedback variants (default: one IO-RAC run named "iorac").
    #[serde(default)]
    pub feedback: Vec<FeedbackSection>,
    /// Reference signal r(t).
    pub reference: SignalConfig,
    /// Disturbance torque added to the motor command.
    pub disturbance: Option<SignalConfig>,
    /// Output settings.
    #[serde(default)]
    pub output: OutputSection,
    /// Analysis settings.
    #[serde(default)]
    pub analysis: AnalysisSection,
}

/// A feedback variant ready to run.
#[derive(Clone, Debug, PartialEq)]
pub struct FeedbackVariant {
    /// Run name.
    pub name: String,
    /// The feedback law.
    pub feedback: Feedback,
}

/// A checked scenario: models loaded, blocks resolved, gains validated, signals built.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// The scenario file.
    pub path: PathBuf,
    /// The document as read (seed overrides applied to the signal configs).
    pub file: ScenarioFile,
    /// The true system.
    pub plant: Model,
    /// The controller view (controller model + blocks + factorisation + J_u).
    pub controller_plant: TreePlant,
    /// Gains shared by all variants.
    pub gains: Gains,
    /// Feedback variants, one closed-loop run each.
    pub variants: Vec<FeedbackVariant>,
    /// Parameter names (block order).
    pub parameter_names: Vec<String>,
    /// True parameter values (NaN where not given).
    pub p_true: Vec<f64>,
    /// Initial estimate.
    pub p_hat0: Vec<f64>,
    /// Adaptation mask.
    pub adapt: Vec<bool>,
    /// `J_u` (also used for the plant: generalized input `J_u^T (u + w)`).
    pub input_jacobian: DMatrix<f64>,
    /// Reference signal.
    pub reference: MultiSine,
    /// Disturbance signal (already scaled per joint).
    pub disturbance: Option<MultiSine>,
    /// Plant step h (s).
    pub step: f64,
    /// Sim steps per control period (k; control at 1-based samples n = k, 2k, ...).
    pub control_every: usize,
    /// Number of samples, `round(duration / h) + 1`.
    pub samples: usize,
}

fn parse_error(text: &str, source: &str, e: toml::de::Error) -> ScenarioError {
    let location = match e.span() {
        Some(span) => {
            let start = span.start.min(text.len());
            let line = text[..start].matches('\n').count() + 1;
            format!("{source}, line {line}")
        }
        None => source.to_string(),
    };
    ScenarioError::Parse {
        location,
        message: e.message().split_whitespace().collect::<Vec<_>>().join(" "),
    }
}

fn load_model(path: &Path) -> Result<Model, DynamicsError> {
    let is_urdf = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("urdf"));
    if !path.exists() {
        return Err(DynamicsError::ModelFile {
            location: path.display().to_string(),
            message: "the model file does not exist".into(),
        });
    }
    if is_urdf {
        iorac_dynamics::urdf::model_from_urdf_file(path)
    } else {
        iorac_dynamics::model_file::load_model_file(path)
    }
}

impl Scenario {
    /// Reads, parses and checks the scenario at `path`, loading its models.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        Self::load_with_seed(path, None)
    }

    /// As [`load`](Self::load), with the scenario's `seed` replaced by `seed` if given.
    pub fn load_with_seed(path: &Path, seed: Option<u64>) -> Result<Self, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        let source = path.display().to_string();
        let mut file: ScenarioFile =
            toml::from_str(&text).map_err(|e| parse_error(&text, &source, e))?;
        if seed.is_some() {
            file.seed = seed;
        }
        let base = path.parent().unwrap_or_else(|| Path::new("."));
        Self::from_file(file, path, base)
    }

    /// Checks a parsed document; model paths are relative to `base_dir`.
    pub fn from_file(
        mut file: ScenarioFile,
        path: &Path,
        base_dir: &Path,
    ) -> Result<Self, ScenarioError> {
        let invalid = |key: &str, message: String| ScenarioError::Invalid {
            path: path.to_path_buf(),
            key: key.to_string(),
            message,
        };
        if let Some(seed) = file.seed {
            if let AmplitudeConfig::Seeded { seed: s, .. } = &mut file.reference.amplitudes {
                *s = seed;
            }
            if let Some(d) = &mut file.disturbance {
                if let AmplitudeConfig::Seeded { seed: s, .. } = &mut d.amplitudes {
                    *s = seed.wrapping_add(1);
                }
            }
        }
        if file.name.is_empty()
            || file
                .name
                .chars()
                .any(|c| !(c.is_ascii_alphanumeric() || c == '_' || c == '-'))
        {
            return Err(invalid(
                "name",
                format!(
                    "'{}' must be non-empty and use only letters, digits, '_' and '-'",
                    file.name
                ),
            ));
        }
        // timing
        let t = &file.timing;
        for (key, v) in [
            ("timing.sim_rate_hz", t.sim_rate_hz),
            ("timing.control_rate_hz", t.control_rate_hz),
            ("timing.duration_s", t.duration_s),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(key, format!("{v} must be finite and > 0")));
            }
        }
        let ratio = t.sim_rate_hz / t.control_rate_hz;
        let control_every = ratio.round();
        if control_every < 1.0 || (ratio - control_every).abs() > 1e-9 * ratio {
            return Err(invalid(
                "timing.control_rate_hz",
                format!(
                    "{} Hz does not divide the sim rate {} Hz; sim_rate_hz / control_rate_hz must be an integer >= 1",
                    t.control_rate_hz, t.sim_rate_hz
                ),
            ));
        }
        let step = 1.0 / t.sim_rate_hz;
        let steps = (t.duration_s * t.sim_rate_hz).round();
        if !(1.0..=1e9).contains(&steps) {
            return Err(invalid(
                "timing.duration_s",
                format!("{} s gives {steps} steps; allowed 1 ..= 1e9", t.duration_s),
            ));
        }
        let samples = steps as usize + 1;
        // models
        let model_err = |key: &str, source: DynamicsError| ScenarioError::Model {
            path: path.to_path_buf(),
            key: key.to_string(),
            source,
        };
        let plant = load_model(&base_dir.join(&file.models.plant))
            .map_err(|e| model_err("models.plant", e))?;
        let controller_model = load_model(&base_dir.join(&file.models.controller))
            .map_err(|e| model_err("models.controller", e))?;
        let nq = plant.nq();
        if controller_model.nq() != nq {
            return Err(invalid(
                "models.controller",
                format!(
                    "the controller model has {} joint coordinates, the plant {nq}; they must match",
                    controller_model.nq()
                ),
            ));
        }
        // initial state
        for (key, v) in [
            ("initial.q", &file.initial.q),
            ("initial.qdot", &file.initial.qdot),
        ] {
            if v.len() != nq {
                return Err(invalid(
                    key,
                    format!("has {} entries, the plant has {nq} joints", v.len()),
                ));
            }
            if let Some((i, x)) = v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
                return Err(invalid(
                    &format!("{key}[{i}]"),
                    format!("{x} is not finite; give finite numbers"),
                ));
            }
        }
        // blocks
        let mut blocks = Vec::with_capacity(file.blocks.len());
        let mut p_true = Vec::new();
        let mut p_hat0 = Vec::new();
        let mut adapt = Vec::new();
        for (k, b) in file.blocks.iter().enumerate() {
            let key = format!("blocks[{k}] '{}'", b.name());
            // One resolution of names for model files and scenarios.
            let entry = b.entry();
            let time = matches!(
                b,
                BlockSection::Bmflc {
                    time_in_regressor: true,
                    ..
                }
            );
            let block = blocks_from_entries(&controller_model, std::slice::from_ref(&entry), time)
                .map_err(|e| match e {
                    ControlError::Block { message, .. } => invalid(&key, message),
                    other => invalid(&key, other.to_string()),
                })?
                .remove(0);
            let n = block.len();
            let (pt, ph, ad) = b.values();
            for (what, v) in [("p_true", pt), ("p_hat0", ph)] {
                if let Some(v) = v {
                    if v.len() != n {
                        return Err(invalid(
                            &key,
                            format!(
                                "{what} has {} entries, the block has {n} parameters",
                                v.len()
                            ),
                        ));
                    }
                    if let Some((i, x)) = v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
                        return Err(invalid(&key, format!("{what}[{i}] = {x} is not finite")));
                    }
                }
            }
            p_true.extend(pt.clone().unwrap_or_else(|| vec![f64::NAN; n]));
            p_hat0.extend(ph.clone().unwrap_or_else(|| vec![0.0; n]));
            match ad {
                None | Some(AdaptSpec::All(true)) => adapt.extend(std::iter::repeat_n(true, n)),
                Some(AdaptSpec::All(false)) => adapt.extend(std::iter::repeat_n(false, n)),
                Some(AdaptSpec::Each(v)) => {
                    if v.len() != n {
                        return Err(invalid(
                            &key,
                            format!("adapt has {} flags, the block has {n} parameters", v.len()),
                        ));
                    }
                    adapt.extend(v.iter().copied());
                }
            }
            blocks.push(block);
        }
        if let Some(dup) = blocks
            .iter()
            .enumerate()
            .find(|(i, b)| blocks[..*i].iter().any(|o| o.name() == b.name()))
        {
            return Err(invalid(
                &format!("blocks[{}]", dup.0),
                format!(
                    "block name '{}' is used twice; names must be unique",
                    dup.1.name()
                ),
            ));
        }
        // controller
        let c = &file.controller;
        let mat = |key: &str, m: &MatrixSpec| m.to_matrix(nq).map_err(|e| invalid(key, e));
        let input_jacobian = match &c.input_jacobian {
            Some(m) => mat("controller.input_jacobian", m)?,
            None => DMatrix::identity(nq, nq),
        };
        if input_jacobian.nrows() != nq {
            return Err(invalid(
                "controller.input_jacobian",
                format!(
                    "has {} rows; the simulator needs one motor per joint ({nq})",
                    input_jacobian.nrows()
                ),
            ));
        }
        let mode = match c.factorisation {
            FactorisationSpec::Christoffel => {
                if c.fd_step.is_some() {
                    return Err(invalid(
                        "controller.fd_step",
                        "only allowed with factorisation = \"reference\"".into(),
                    ));
                }
                CoriolisMode::Exact(Factorisation::Christoffel)
            }
            FactorisationSpec::BodyJacobian => {
                if c.fd_step.is_some() {
                    return Err(invalid(
                        "controller.fd_step",
                        "only allowed with factorisation = \"reference\"".into(),
                    ));
                }
                CoriolisMode::Exact(Factorisation::BodyJacobian)
            }
            FactorisationSpec::Reference => CoriolisMode::Reference {
                fd_step: c.fd_step.unwrap_or(step),
            },
        };
        let np: usize = blocks.iter().map(|b| b.len()).sum();
        let gamma_inv = c
            .gamma_inv
            .to_matrix(np)
            .map_err(|e| invalid("controller.gamma_inv", e))?;
        if gamma_inv.nrows() != np {
            return Err(invalid(
                "controller.gamma_inv",
                format!(
                    "has {} rows, expected {np} (one per parameter)",
                    gamma_inv.nrows()
                ),
            ));
        }
        let gains = Gains {
            k1: mat("controller.k1", &c.k1)?,
            k2: mat("controller.k2", &c.k2)?,
            k3: mat("controller.k3", &c.k3)?,
            c1: c.c1,
            c2: c.c2.unwrap_or(2.0),
            jw: mat("controller.jw", &c.jw)?,
            gamma_inv,
        };
        for (key, m) in [
            ("controller.k1", &gains.k1),
            ("controller.k2", &gains.k2),
            ("controller.k3", &gains.k3),
        ] {
            if m.nrows() != nq {
                return Err(invalid(key, format!("must be {nq} x {nq}")));
            }
        }
        let control_err = |key: &str, source: ControlError| ScenarioError::Control {
            path: path.to_path_buf(),
            key: key.to_string(),
            source,
        };
        let controller_plant =
            TreePlant::new(controller_model, blocks, mode, input_jacobian.clone())
                .map_err(|e| control_err("blocks", e))?;
        let parameter_names = controller_plant.parameter_names();
        // feedback variants
        let sections = if file.feedback.is_empty() {
            vec![FeedbackSection {
                name: "iorac".into(),
                kind: FeedbackKind::Iorac,
                switching_gain: None,
                sharpness: None,
            }]
        } else {
            file.feedback.clone()
        };
        let mut variants = Vec::with_capacity(sections.len());
        for (k, f) in sections.iter().enumerate() {
            let key = format!("feedback[{k}] '{}'", f.name);
            if f.name.is_empty()
                || f.name
                    .chars()
                    .any(|c| !(c.is_ascii_alphanumeric() || c == '_' || c == '-'))
            {
                return Err(invalid(
                    &key,
                    "name must be non-empty and use only letters, digits, '_' and '-'".into(),
                ));
            }
            if sections[..k].iter().any(|o| o.name == f.name) {
                return Err(invalid(&key, "feedback names must be unique".into()));
            }
            let feedback = match f.kind {
                FeedbackKind::Iorac | FeedbackKind::Pd => {
                    if f.switching_gain.is_some() || f.sharpness.is_some() {
                        return Err(invalid(
                            &key,
                            "switching_gain and sharpness are only allowed with kind = \"smc\""
                                .into(),
                        ));
                    }
                    if f.kind == FeedbackKind::Iorac {
                        Feedback::IoRac
                    } else {
                        Feedback::Pd
                    }
                }
                FeedbackKind::Smc => {
                    let (Some(k_s), Some(c_s)) = (&f.switching_gain, f.sharpness) else {
                        return Err(invalid(
                            &key,
                            "kind = \"smc\" needs switching_gain (one per joint) and sharpness"
                                .into(),
                        ));
                    };
                    Feedback::SlidingMode {
                        switching_gain: DVector::from_column_slice(k_s),
                        sharpness: c_s,
                    }
                }
            };
            // Validates gains, SMC gains, p_hat0 and the mask now rather than at run time.
            Controller::new(
                controller_plant.clone(),
                gains.clone(),
                feedback.clone(),
                &p_hat0,
                adapt.clone(),
            )
            .map_err(|e| {
                control_err(
                    if matches!(e, ControlError::Gain { .. }) {
                        "controller"
                    } else {
                        &key
                    },
                    e,
                )
            })?;
            variants.push(FeedbackVariant {
                name: f.name.clone(),
                feedback,
            });
        }
        // signals
        let sig_err = |key: &str, source: SimError| ScenarioError::Signal {
            path: path.to_path_buf(),
            key: key.to_string(),
            source,
        };
        let reference = file
            .reference
            .build()
            .map_err(|e| sig_err("reference", e))?;
        if reference.dims() != nq {
            return Err(invalid(
                "reference",
                format!(
                    "has {} dimensions, the plant has {nq} joints",
                    reference.dims()
                ),
            ));
        }
        let disturbance = match &file.disturbance {
            Some(d) => {
                let s = d.build().map_err(|e| sig_err("disturbance", e))?;
                if s.dims() != nq {
                    return Err(invalid(
                        "disturbance",
                        format!("has {} dimensions, expected {nq}", s.dims()),
                    ));
                }
                Some(s)
            }
            None => None,
        };
        if file.output.csv_stride == 0 {
            return Err(invalid("output.csv_stride", "must be >= 1".into()));
        }
        if !(file.output.regressor_every_s.is_finite() && file.output.regressor_every_s >= 0.0) {
            return Err(invalid(
                "output.regressor_every_s",
                "must be finite and >= 0".into(),
            ));
        }
        Ok(Self {
            path: path.to_path_buf(),
            plant,
            gains,
            variants,
            parameter_names,
            p_true,
            p_hat0,
            adapt,
            input_jacobian,
            reference,
            disturbance,
            step,
            control_every: control_every as usize,
            samples,
            controller_plant,
            file,
        })
    }

    /// A fresh controller for feedback variant `index`.
    pub fn controller(&self, index: usize) -> Result<Controller<TreePlant>, ControlError> {
        let v = &self.variants[index.min(self.variants.len() - 1)];
        Controller::new(
            self.controller_plant.clone(),
            self.gains.clone(),
            v.feedback.clone(),
            &self.p_hat0,
            self.adapt.clone(),
        )
    }

    /// Number of joint coordinates.
    pub fn nq(&self) -> usize {
        self.plant.nq()
    }

    /// Number of uncertain parameters.
    pub fn np(&self) -> usize {
        self.controller_plant.np()
    }

    /// Sample time `t_n = (n - 1) h` of the 1-based sample `n`, computed as
    /// `(n - 1) / sim_rate_hz` (one rounding).
    pub fn time_of(&self, n: usize) -> f64 {
        (n as f64 - 1.0) / self.file.timing.sim_rate_hz
    }

    /// The seeds actually used by the seeded signals `(reference, disturbance)`.
    pub fn seeds(&self) -> (Option<u64>, Option<u64>) {
        let seed_of = |c: &SignalConfig| match c.amplitudes {
            AmplitudeConfig::Seeded { seed, .. } => Some(seed),
            _ => None,
        };
        (
            seed_of(&self.file.reference),
            self.file.disturbance.as_ref().and_then(seed_of),
        )
    }
}
