//! Scenario files of the TAWE experiments (paper Fig. 6, experiments §2, spec tawe.md §12):
//! the TOML schema, its validation and the objects it builds (models, signals, filter
//! settings, controller settings). Every table rejects unknown keys; every error names the
//! file and the key and fits on one line.
//!
//! # Schema
//!
//! ```toml
//! name = "fig6d"
//! description = "..."                   # optional
//! experiment = "tawe"                   # selects this runner in `iorac run` / `reproduce`
//! kinematics = "identified"             # "known" (Fig. 6 a-c) | "identified" (WKI, d-f)
//!
//! [models]
//! plant = "../models/tawe/plant.toml"
//! controller = "../models/tawe/controller.toml"
//!
//! [timing]                              # optional; these are the defaults
//! sim_rate_hz = 500.0
//! control_rate_hz = 250.0
//! duration_s = 120.0                    # required
//! warmup_s = 30.0                       # identified kinematics: WKI initialisation
//! warmup_noise_offset_s = 120.0         # the warm-up reads the noise at t + offset
//!
//! [initial]                             # optional
//! state = "consistent"                  # | "zero" (the reference's slightly open chain)
//!
//! [signals]                             # seeded catalogue signals (est. §3.2)
//! seed = 1                              # reference seed; tremor seed+1, disturbance
//!                                       # seed+2, displacement noise seed+3, Euler seed+4
//! tremor = true                         # user torques u1, u2
//! disturbance = true                    # added to the servo torques
//! noise = true                          # IMU measurement noise
//!
//! [controller]                          # optional; spec tawe.md §10.1 defaults
//! k1 = 4.0
//! k2 = 0.25
//! k3 = 2.0
//! c1 = 2.0
//! c2 = 2.0
//! jw_scale = 0.5
//! gamma_hand = [1.0, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 1.0, 1.0, 1.0]
//! gamma_damping = 10.0
//! geometry_tolerance = 1e-6
//!
//! [controller.bmflc]                    # optional: the BMFLC block (run f)
//! frequencies = { kind = "linspace", lo_hz = 2.0, hi_hz = 7.0, n = 16 }
//! gamma = 10.0
//!
//! [defects]                             # optional; the paper's intent is the default
//! bmflc_regressor = "time"              # | "constant" (est. D1: sin/cos without t)
//! noise = "running"                     # | "frozen" (est. D2: one sample, t = 150 s)
//! c_w = "estimate"                      # | "filter_step" (est. D3: c_w = Δt)
//! damping_velocity = "estimated"        # | "true" (est. D4)
//! velocity_product = "exact"            # | "reference" (tawe D1: doubled term)
//!
//! [ekf]                                 # optional covariance overrides (est. §1.7);
//! p0 = 1e-6                             # number (x I), list (diagonal) or rows
//!
//! [output]                              # optional
//! csv_stride = 5                        # timeseries.csv every k-th sample
//! parameter_every_s = 0.1               # estimate snapshots
//!
//! [analysis]                            # optional; experiments §2 defaults
//! known_windows = [[0.0, 10.0], [10.0, 60.0]]
//! error_window = [20.0, 120.0]
//! tremor_window_s = 40.0                # the last 40 s
//! tremor_band_hz = [2.0, 7.0]
//! ```

// The error type is the scenario module's `ScenarioError` (one error type for every
// scenario file); it is returned once per load, so its size does not matter.
#![allow(clippy::result_large_err)]

use std::path::{Path, PathBuf};

use iorac_control::DampingVelocity;
use iorac_dynamics::model_file::{load_constrained_model_file, parse_model_file, ModelFile};
use iorac_dynamics::{ConstrainedDynamicsSettings, Stabilisation, VelocityProduct};
use iorac_estimation::ekf::EkfCovariances;
use iorac_estimation::wki::WkiSettings;
use nalgebra::SMatrix;
use serde::{Deserialize, Serialize};

use super::control::{BmflcSettings, ControllerSettings, Kinematics};
use super::plant::TawePlant;
use crate::scenario::{MatrixSpec, ModelsSection, ScenarioError};
use crate::signals::{catalogue, FrequencyConfig, MultiSine};

/// Which wrist kinematics the controller uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum KinematicsSpec {
    /// True geometry and states (Fig. 6 a-c).
    Known,
    /// WKI filter (Fig. 6 d-f).
    Identified,
}

/// `[timing]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaweTiming {
    /// Plant rate (Hz).
    #[serde(default = "default_sim_rate")]
    pub sim_rate_hz: f64,
    /// Controller and filter rate (Hz); must divide the plant rate.
    #[serde(default = "default_control_rate")]
    pub control_rate_hz: f64,
    /// Length of each run (s).
    pub duration_s: f64,
    /// WKI initialisation length (s).
    #[serde(default = "default_warmup")]
    pub warmup_s: f64,
    /// Time offset of the noise samples during the initialisation (s).
    #[serde(default = "default_noise_offset")]
    pub warmup_noise_offset_s: f64,
}

fn default_sim_rate() -> f64 {
    500.0
}
fn default_control_rate() -> f64 {
    250.0
}
fn default_warmup() -> f64 {
    30.0
}
fn default_noise_offset() -> f64 {
    120.0
}

/// Initial plant state.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InitialState {
    /// `q_r = 0`, `qdot = 0` with the dependent coordinates solved by Newton (closed chain).
    #[default]
    Consistent,
    /// `q = 0`, `qdot = 0` as in the reference (residual up to 2e-5, spec §4.2).
    Zero,
}

/// `[initial]`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialSection {
    /// The initial state.
    #[serde(default)]
    pub state: InitialState,
}

/// `[signals]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SignalsSection {
    /// Seed of the reference; the others use seed + 1 ... seed + 4.
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Tremor torques on the user inputs.
    #[serde(default)]
    pub tremor: bool,
    /// Disturbance on the servo torques.
    #[serde(default)]
    pub disturbance: bool,
    /// IMU measurement noise.
    #[serde(default)]
    pub noise: bool,
}

fn default_seed() -> u64 {
    1
}

impl Default for SignalsSection {
    fn default() -> Self {
        Self {
            seed: 1,
            tremor: false,
            disturbance: false,
            noise: false,
        }
    }
}

/// `[controller.bmflc]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BmflcSection {
    /// Frequencies of the combiner.
    pub frequencies: FrequencyConfig,
    /// `Gamma_3^-1` (times I).
    #[serde(default = "default_gamma_bmflc")]
    pub gamma: f64,
}

fn default_gamma_bmflc() -> f64 {
    10.0
}

/// `[controller]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaweControllerSection {
    /// K1 (times I2).
    #[serde(default = "d_k1")]
    pub k1: f64,
    /// K2 (times I2).
    #[serde(default = "d_k2")]
    pub k2: f64,
    /// K3 (times I2).
    #[serde(default = "d_k3")]
    pub k3: f64,
    /// c1.
    #[serde(default = "d_c1")]
    pub c1: f64,
    /// c2.
    #[serde(default = "d_c2")]
    pub c2: f64,
    /// `J_w = jw_scale J_u,r(q_0)`.
    #[serde(default = "d_jw")]
    pub jw_scale: f64,
    /// `Gamma_1^-1` diagonal (10).
    #[serde(default = "d_gamma_hand")]
    pub gamma_hand: Vec<f64>,
    /// `Gamma_2^-1` (times I9).
    #[serde(default = "d_gamma_damping")]
    pub gamma_damping: f64,
    /// Geometry change that triggers an update of the controller model's wrist placements (m, rad).
    #[serde(default = "d_tolerance")]
    pub geometry_tolerance: f64,
    /// The BMFLC block.
    pub bmflc: Option<BmflcSection>,
}

fn d_k1() -> f64 {
    4.0
}
fn d_k2() -> f64 {
    0.25
}
fn d_k3() -> f64 {
    2.0
}
fn d_c1() -> f64 {
    2.0
}
fn d_c2() -> f64 {
    2.0
}
fn d_jw() -> f64 {
    0.5
}
fn d_gamma_hand() -> Vec<f64> {
    vec![1.0, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 1.0, 1.0, 1.0]
}
fn d_gamma_damping() -> f64 {
    10.0
}
fn d_tolerance() -> f64 {
    1e-6
}

impl Default for TaweControllerSection {
    fn default() -> Self {
        Self {
            k1: d_k1(),
            k2: d_k2(),
            k3: d_k3(),
            c1: d_c1(),
            c2: d_c2(),
            jw_scale: d_jw(),
            gamma_hand: d_gamma_hand(),
            gamma_damping: d_gamma_damping(),
            geometry_tolerance: d_tolerance(),
            bmflc: None,
        }
    }
}

/// est. D1: the BMFLC regressor.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BmflcRegressor {
    /// `[sin(w t); cos(w t)]` (supplemental Eq. 29).
    #[default]
    Time,
    /// Constant regressor (the reference's `sin(w)`, `cos(w)`; here `t = 0`).
    Constant,
}

/// est. D2: measurement-noise indexing in the runs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NoiseIndexing {
    /// The noise sample of the run's own time.
    #[default]
    Running,
    /// One sample (the record's last, t = warm-up + offset) at every step.
    Frozen,
}

/// est. D3: the `c_w` of the controller's SP row.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CouplingSource {
    /// The filter's estimate (state 5).
    #[default]
    Estimate,
    /// The filter step `Δt = 0.004` (the reference).
    FilterStep,
}

/// est. D4: velocities of the damping block.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DampingVelocitySpec {
    /// The controller's (estimated) velocities, `T qdot_r`.
    #[default]
    Estimated,
    /// The simulation's true velocities of all 9 coordinates.
    True,
}

/// tawe D1: velocity-product term of the plant's constraint.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VelocityProductSpec {
    /// `Jdot qdot`.
    #[default]
    Exact,
    /// The reference's doubled term.
    Reference,
}

/// `[defects]`: switches for the reference's defects; defaults are the paper's intent.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DefectsSection {
    /// est. D1.
    #[serde(default)]
    pub bmflc_regressor: BmflcRegressor,
    /// est. D2.
    #[serde(default)]
    pub noise: NoiseIndexing,
    /// est. D3.
    #[serde(default)]
    pub c_w: CouplingSource,
    /// est. D4.
    #[serde(default)]
    pub damping_velocity: DampingVelocitySpec,
    /// tawe D1.
    #[serde(default)]
    pub velocity_product: VelocityProductSpec,
}

/// `[ekf]`: covariance overrides of the WKI filter (est. §1.7); unspecified matrices keep
/// the reference values.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EkfSection {
    /// `P0` (17 x 17), symmetric positive definite.
    pub p0: Option<MatrixSpec>,
    /// `Q` (7 x 7).
    pub q: Option<MatrixSpec>,
    /// `R` (7 x 7).
    pub r: Option<MatrixSpec>,
    /// `Q_base` (17 x 17).
    pub q_base: Option<MatrixSpec>,
    /// `R_base` (8 x 8).
    pub r_base: Option<MatrixSpec>,
}

/// `[output]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaweOutput {
    /// Write every k-th sample to `timeseries.csv`.
    #[serde(default = "d_stride")]
    pub csv_stride: usize,
    /// Period of the estimate snapshots (s).
    #[serde(default = "d_every")]
    pub parameter_every_s: f64,
}

fn d_stride() -> usize {
    5
}
fn d_every() -> f64 {
    0.1
}

impl Default for TaweOutput {
    fn default() -> Self {
        Self {
            csv_stride: d_stride(),
            parameter_every_s: d_every(),
        }
    }
}

/// `[analysis]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaweAnalysis {
    /// Error windows of the known-kinematics runs (s).
    #[serde(default = "d_known_windows")]
    pub known_windows: Vec<[f64; 2]>,
    /// RMS and mean error window of the WKI runs (s).
    #[serde(default = "d_error_window")]
    pub error_window: [f64; 2],
    /// Length of the final window of the tremor-band RMS (s).
    #[serde(default = "d_tremor_window")]
    pub tremor_window_s: f64,
    /// Tremor band (Hz).
    #[serde(default = "d_band")]
    pub tremor_band_hz: [f64; 2],
}

fn d_known_windows() -> Vec<[f64; 2]> {
    vec![[0.0, 10.0], [10.0, 60.0]]
}
fn d_error_window() -> [f64; 2] {
    [20.0, 120.0]
}
fn d_tremor_window() -> f64 {
    40.0
}
fn d_band() -> [f64; 2] {
    [2.0, 7.0]
}

impl Default for TaweAnalysis {
    fn default() -> Self {
        Self {
            known_windows: d_known_windows(),
            error_window: d_error_window(),
            tremor_window_s: d_tremor_window(),
            tremor_band_hz: d_band(),
        }
    }
}

/// The whole TAWE scenario file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaweFile {
    /// Scenario name (output directory).
    pub name: String,
    /// Free text.
    pub description: Option<String>,
    /// Must be "tawe".
    pub experiment: String,
    /// Kinematics source.
    pub kinematics: KinematicsSpec,
    /// Model files.
    pub models: ModelsSection,
    /// Timing.
    pub timing: TaweTiming,
    /// Initial state.
    #[serde(default)]
    pub initial: InitialSection,
    /// Signals.
    #[serde(default)]
    pub signals: SignalsSection,
    /// Controller.
    #[serde(default)]
    pub controller: TaweControllerSection,
    /// Defect switches.
    #[serde(default)]
    pub defects: DefectsSection,
    /// Filter covariances.
    #[serde(default)]
    pub ekf: EkfSection,
    /// Outputs.
    #[serde(default)]
    pub output: TaweOutput,
    /// Analysis windows.
    #[serde(default)]
    pub analysis: TaweAnalysis,
}

/// The signals of a scenario.
#[derive(Clone, Debug)]
pub struct TaweSignals {
    /// Reference r (rad), rows [RUD, FE].
    pub reference: MultiSine,
    /// Tremor torques (N m), if on.
    pub tremor: Option<MultiSine>,
    /// Servo disturbance (N m), if on.
    pub disturbance: Option<MultiSine>,
    /// Displacement noise (m) and Euler-angle noise (rad), if on.
    pub noise: Option<(MultiSine, MultiSine)>,
}

/// A loaded and checked TAWE scenario.
#[derive(Clone, Debug)]
pub struct TaweScenario {
    /// The file as read.
    pub file: TaweFile,
    /// Its path.
    pub path: PathBuf,
    /// The true plant.
    pub plant: TawePlant,
    /// The plant model's path (resolved).
    pub plant_source: PathBuf,
    /// The controller's model description.
    pub controller_model: ModelFile,
    /// The controller model's path (as given, resolved).
    pub controller_source: PathBuf,
    /// Signals.
    pub signals: TaweSignals,
    /// Filter settings (identified kinematics).
    pub wki: WkiSettings,
    /// Controller settings.
    pub controller: ControllerSettings,
    /// Kinematics source.
    pub kinematics: Kinematics,
    /// Plant step (s).
    pub step: f64,
    /// Plant steps per control step.
    pub control_every: usize,
    /// Samples per run (`duration / h + 1`).
    pub samples: usize,
    /// Samples of the warm-up.
    pub warmup_samples: usize,
}

fn invalid(path: &Path, key: &str, message: impl Into<String>) -> ScenarioError {
    ScenarioError::Invalid {
        path: path.to_path_buf(),
        key: key.to_string(),
        message: message.into(),
    }
}

/// Whether the TOML text is a TAWE scenario (`experiment = "tawe"`).
pub fn is_tawe_scenario(text: &str) -> bool {
    text.parse::<toml::Table>()
        .ok()
        .and_then(|t| {
            t.get("experiment")
                .and_then(|v| v.as_str().map(|s| s == "tawe"))
        })
        .unwrap_or(false)
}

fn covariance<const R: usize, const C: usize>(
    path: &Path,
    key: &str,
    spec: &Option<MatrixSpec>,
    default: SMatrix<f64, R, C>,
) -> Result<SMatrix<f64, R, C>, ScenarioError> {
    let Some(spec) = spec else {
        return Ok(default);
    };
    let m = spec.to_matrix(C).map_err(|m| invalid(path, key, m))?;
    if m.nrows() != R {
        return Err(invalid(
            path,
            key,
            format!("has {} rows, expected {R}", m.nrows()),
        ));
    }
    Ok(SMatrix::<f64, R, C>::from_fn(|i, j| m[(i, j)]))
}

impl TaweScenario {
    /// Reads and checks a scenario file; `seed` (if given) overrides `signals.seed`.
    pub fn load(path: &Path, seed: Option<u64>) -> Result<Self, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_str(&text, path, seed)
    }

    /// [`TaweScenario::load`] from text (`path` names the file and locates the models).
    pub fn from_str(text: &str, path: &Path, seed: Option<u64>) -> Result<Self, ScenarioError> {
        let mut file: TaweFile = toml::from_str(text).map_err(|e| {
            let line = e
                .span()
                .map(|s| text[..s.start.min(text.len())].lines().count().max(1));
            ScenarioError::Parse {
                location: match line {
                    Some(l) => format!("{}:{l}", path.display()),
                    None => path.display().to_string(),
                },
                message: e.message().replace('\n', " "),
            }
        })?;
        if let Some(s) = seed {
            file.signals.seed = s;
        }
        if file.experiment != "tawe" {
            return Err(invalid(
                path,
                "experiment",
                format!(
                    "'{}' is not a TAWE scenario; expected \"tawe\"",
                    file.experiment
                ),
            ));
        }
        let t = &file.timing;
        let positive = |key: &str, v: f64| -> Result<(), ScenarioError> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(invalid(path, key, format!("{v} must be finite and > 0")))
            }
        };
        positive("timing.sim_rate_hz", t.sim_rate_hz)?;
        positive("timing.control_rate_hz", t.control_rate_hz)?;
        positive("timing.duration_s", t.duration_s)?;
        let ratio = t.sim_rate_hz / t.control_rate_hz;
        let control_every = ratio.round() as usize;
        if control_every < 1 || (ratio - control_every as f64).abs() > 1e-9 {
            return Err(invalid(
                path,
                "timing.control_rate_hz",
                format!(
                    "{} Hz does not divide the plant rate {} Hz",
                    t.control_rate_hz, t.sim_rate_hz
                ),
            ));
        }
        if !(t.warmup_s.is_finite() && t.warmup_s >= 0.0) {
            return Err(invalid(path, "timing.warmup_s", "must be finite and >= 0"));
        }
        if !(t.warmup_noise_offset_s.is_finite() && t.warmup_noise_offset_s >= 0.0) {
            return Err(invalid(
                path,
                "timing.warmup_noise_offset_s",
                "must be finite and >= 0",
            ));
        }
        let step = 1.0 / t.sim_rate_hz;
        let samples = (t.duration_s * t.sim_rate_hz).round() as usize + 1;
        let warmup_samples = (t.warmup_s * t.sim_rate_hz).round() as usize + 1;
        let dir = path.parent().unwrap_or_else(|| Path::new("."));
        let plant_path = dir.join(&file.models.plant);
        let cm =
            load_constrained_model_file(&plant_path).map_err(|source| ScenarioError::Model {
                path: path.to_path_buf(),
                key: "models.plant".into(),
                source,
            })?;
        let settings = ConstrainedDynamicsSettings {
            stabilisation: Stabilisation::soft(100.0),
            velocity_product: match file.defects.velocity_product {
                VelocityProductSpec::Exact => VelocityProduct::Exact,
                VelocityProductSpec::Reference => VelocityProduct::Reference,
            },
        };
        let plant = TawePlant::new(cm, settings).map_err(|source| ScenarioError::Model {
            path: path.to_path_buf(),
            key: "models.plant".into(),
            source,
        })?;
        let controller_source = dir.join(&file.models.controller);
        let text_c = std::fs::read_to_string(&controller_source).map_err(|e| {
            invalid(
                path,
                "models.controller",
                format!("cannot read {}: {e}", controller_source.display()),
            )
        })?;
        let controller_model = parse_model_file(&text_c, &controller_source.display().to_string())
            .map_err(|source| ScenarioError::Model {
                path: path.to_path_buf(),
                key: "models.controller".into(),
                source,
            })?;
        // Signals (est. §3.2).
        let seed = file.signals.seed;
        let build = |key: &str, c: crate::signals::SignalConfig| {
            c.build().map_err(|source| ScenarioError::Signal {
                path: path.to_path_buf(),
                key: key.to_string(),
                source,
            })
        };
        let signals = TaweSignals {
            reference: build("signals.reference", catalogue::tawe_reference(seed))?,
            tremor: if file.signals.tremor {
                Some(build("signals.tremor", catalogue::tawe_tremor(seed + 1))?)
            } else {
                None
            },
            disturbance: if file.signals.disturbance {
                Some(build(
                    "signals.disturbance",
                    catalogue::tawe_disturbance(seed + 2),
                )?)
            } else {
                None
            },
            noise: if file.signals.noise {
                Some((
                    build(
                        "signals.noise",
                        catalogue::tawe_displacement_noise(seed + 3),
                    )?,
                    build("signals.noise", catalogue::tawe_euler_noise(seed + 4))?,
                ))
            } else {
                None
            },
        };
        // Filter settings (est. §1.7) with overrides; a bad covariance is a one-line error.
        let mut wki = WkiSettings::default();
        let e = &file.ekf;
        let c = &wki.covariances;
        let covariances = EkfCovariances {
            p0: covariance(path, "ekf.p0", &e.p0, c.p0)?,
            q: covariance(path, "ekf.q", &e.q, c.q)?,
            r: covariance(path, "ekf.r", &e.r, c.r)?,
            q_base: covariance(path, "ekf.q_base", &e.q_base, c.q_base)?,
            r_base: covariance(path, "ekf.r_base", &e.r_base, c.r_base)?,
        };
        covariances
            .validate()
            .map_err(|err| invalid(path, "ekf", err.to_string()))?;
        wki.covariances = covariances;
        // Controller settings.
        let cs = &file.controller;
        if cs.gamma_hand.len() != 10 {
            return Err(invalid(
                path,
                "controller.gamma_hand",
                format!(
                    "has {} entries; the hand block has 10 parameters",
                    cs.gamma_hand.len()
                ),
            ));
        }
        let mut gamma_hand = [0.0; 10];
        gamma_hand.copy_from_slice(&cs.gamma_hand);
        for (key, v) in [
            ("controller.gamma_damping", cs.gamma_damping),
            ("controller.jw_scale", cs.jw_scale),
        ] {
            if !v.is_finite() {
                return Err(invalid(path, key, format!("{v} must be finite")));
            }
        }
        if !(cs.geometry_tolerance.is_finite() && cs.geometry_tolerance >= 0.0) {
            return Err(invalid(
                path,
                "controller.geometry_tolerance",
                "must be finite and >= 0",
            ));
        }
        let bmflc = match &cs.bmflc {
            Some(b) => {
                let f = b.frequencies.values();
                if f.is_empty() || f.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
                    return Err(invalid(
                        path,
                        "controller.bmflc.frequencies",
                        "needs at least one finite frequency > 0 Hz",
                    ));
                }
                Some(BmflcSettings {
                    frequencies_hz: f,
                    time_in_regressor: file.defects.bmflc_regressor == BmflcRegressor::Time,
                    gamma: b.gamma,
                })
            }
            None => None,
        };
        let controller = ControllerSettings {
            k1: cs.k1,
            k2: cs.k2,
            k3: cs.k3,
            c1: cs.c1,
            c2: cs.c2,
            jw_scale: cs.jw_scale,
            gamma_hand,
            gamma_damping: cs.gamma_damping,
            bmflc,
            damping_velocity: match file.defects.damping_velocity {
                DampingVelocitySpec::Estimated => DampingVelocity::Reduced,
                DampingVelocitySpec::True => DampingVelocity::External,
            },
            geometry_tolerance: cs.geometry_tolerance,
        };
        let [a, b] = file.analysis.error_window;
        if !(a.is_finite() && b.is_finite() && a < b) {
            return Err(invalid(
                path,
                "analysis.error_window",
                "needs start < end (s)",
            ));
        }
        let kinematics = match file.kinematics {
            KinematicsSpec::Known => Kinematics::Known,
            KinematicsSpec::Identified => Kinematics::Identified,
        };
        Ok(Self {
            path: path.to_path_buf(),
            plant,
            plant_source: plant_path,
            controller_model,
            controller_source,
            signals,
            wki,
            controller,
            kinematics,
            step,
            control_every,
            samples,
            warmup_samples,
            file,
        })
    }

    /// Time of the 1-based sample `n` of a run: `(n - 1) h`.
    pub fn time_of(&self, n: usize) -> f64 {
        (n - 1) as f64 * self.step
    }
}
