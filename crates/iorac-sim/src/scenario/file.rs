//! The scenario document as written: serde types of every TOML table (the parse stage).
//! Nothing here checks values against each other or against the models; that is
//! [`super::compile()`]. Every table rejects unknown keys.

use serde::{Deserialize, Serialize};

use super::matrix::MatrixSpec;
use crate::signals::FrequencyConfig;

/// The whole scenario file (see the module documentation of [`super`] for the schema).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// Scenario name: output directory and report heading.
    pub name: String,
    /// Free text.
    pub description: Option<String>,
    /// Base seed of the seeded signals (signal seed = `seed + seed_offset`); default 1.
    pub seed: Option<u64>,
    /// Model files.
    pub models: ModelsSection,
    /// Rates and span.
    pub timing: TimingSection,
    /// Initial state.
    #[serde(default)]
    pub initial: InitialSection,
    /// Options of the simulated plant.
    #[serde(default)]
    pub plant: PlantSection,
    /// The motors (the controller's command `u`) and their input map.
    #[serde(default)]
    pub actuation: ActuationSection,
    /// Torques the wearer applies (e.g. tremor), each about an axis on a body.
    #[serde(default)]
    pub user_torques: Vec<UserTorqueSection>,
    /// Uncertain-parameter blocks (`p` = the blocks in this order).
    #[serde(default)]
    pub blocks: Vec<BlockSection>,
    /// Gains and options shared by every feedback variant.
    pub controller: ControllerSection,
    /// Feedback variants: one closed-loop run each (default one IO-RAC run "iorac").
    #[serde(default)]
    pub feedback: Vec<FeedbackSection>,
    /// Reference `r(t)` of the controlled coordinates.
    pub reference: SignalSection,
    /// Torque added to every motor command at every plant step.
    pub disturbance: Option<SignalSection>,
    /// The wearer's torques, one row per `[[user_torques]]` entry.
    pub user_torque: Option<SignalSection>,
    /// A state estimator between the sensors and the controller.
    pub estimator: Option<EstimatorSection>,
    /// A phase before the run in which only the estimator runs.
    pub warmup: Option<WarmupSection>,
    /// What is recorded and written.
    #[serde(default)]
    pub output: OutputSection,
    /// Settings of the generic figures of merit.
    #[serde(default)]
    pub metrics: MetricsSection,
    /// An analysis of a case study, read by the crate that provides it (`kind` selects it).
    pub analysis: Option<toml::Table>,
}

/// `[models]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelsSection {
    /// The true system (a TOML model description or a `.urdf`), relative to the scenario.
    pub plant: String,
    /// The controller's model (the known part), with the same joints as the plant; default
    /// the plant's file (then the blocks' `nominal` gives the controller's known inertia).
    pub controller: Option<String>,
}

/// `[timing]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimingSection {
    /// Plant (RK4) rate (Hz).
    pub sim_rate_hz: f64,
    /// Controller rate (Hz); `sim_rate_hz / control_rate_hz` must be an integer >= 1.
    pub control_rate_hz: f64,
    /// Simulated span (s): samples at `t = 0, h, ..., duration_s`.
    pub duration_s: f64,
}

/// `[initial]`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialSection {
    /// Controlled coordinates at t = 0 (rad; a tree: every joint, a closed chain: the
    /// independent coordinates); default zeros.
    pub q: Option<Vec<f64>>,
    /// Their rates (rad/s); default zeros.
    pub qdot: Option<Vec<f64>>,
    /// Closed chains: solve the dependent coordinates so that the chain is closed (default
    /// true); `false` starts every dependent coordinate at 0.
    pub solve_closure: Option<bool>,
}

/// `[plant]`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantSection {
    /// Closed chains: drift stabilisation of the constraint, `rddot + a rdot + b r = 0`.
    pub stabilisation: Option<StabilisationSpec>,
    /// Closed chains: the constraint's velocity-product term.
    #[serde(default)]
    pub velocity_product: VelocityProductSpec,
}

/// Baumgarte gains of a closed chain.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StabilisationSpec {
    /// Velocity gain a (1/s).
    pub velocity_gain: f64,
    /// Position gain b (1/s^2).
    pub position_gain: f64,
}

/// The velocity-product term of the closed-chain plant.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VelocityProductSpec {
    /// `Jdot qdot` (default).
    #[default]
    Exact,
    /// The authors' term (departure TAWE-D1), only to reproduce their trajectories.
    Authors,
}

/// `[actuation]`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuationSection {
    /// One motor on each of these joints (torque on the joint coordinate).
    pub joints: Option<Vec<String>>,
    /// A constant input Jacobian `J_u` (motors x joints) of a tree model.
    pub input_jacobian: Option<MatrixSpec>,
}

/// One `[[user_torques]]` entry: a torque about a fixed axis acting on a body.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UserTorqueSection {
    /// Name (CSV column `u_user.<name>`).
    pub name: String,
    /// A frame fixed on the body the torque acts on.
    pub body_frame: String,
    /// The frame in which `axis` is given.
    pub axis_frame: String,
    /// The axis (normalised).
    pub axis: [f64; 3],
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

/// One `[[blocks]]` entry: an uncertain-parameter block of the controller's model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BlockSection {
    /// `paper_body` | `paper_body_full_inertia` | `rigid_body` | `joint_damping` | `bmflc`.
    pub kind: String,
    /// Block name (prefix of its parameter names).
    pub name: String,
    /// Body carrying the parameters (body blocks).
    pub body: Option<String>,
    /// The four load-tetrahedron vertex frames (paper bodies).
    pub vertices: Option<Vec<String>>,
    /// Joints (damping and BMFLC blocks).
    pub joints: Option<Vec<String>>,
    /// Frequencies of a BMFLC block.
    pub frequencies: Option<FrequencyConfig>,
    /// BMFLC: regressor `[sin(w t); cos(w t)]` (true, default) or the authors' time-less
    /// one (false, departure EST-D1).
    pub time_in_regressor: Option<bool>,
    /// Body blocks: the controller's known inertia of the body, `"zero"`, `"model"` (the
    /// controller model's own, default) or `{ mass, com, inertia }` (about the centre of mass).
    #[serde(default, skip_serializing)]
    pub nominal: Option<iorac_dynamics::model_file::Nominal>,
    /// True values (for parameter errors; a rigid-body block defaults to the plant's inertia
    /// minus the nominal).
    pub p_true: Option<Vec<f64>>,
    /// Initial estimates (default zeros).
    pub p_hat0: Option<Vec<f64>>,
    /// Which parameters adapt (default all).
    pub adapt: Option<AdaptSpec>,
    /// This block's part of `Gamma^-1`: a number (times I) or the diagonal.
    pub gamma_inv: Option<MatrixSpec>,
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
    /// The authors' forward-difference form (departure ARM-D3), tree models only.
    Reference,
}

/// `J_w`: a matrix, or a multiple of the input Jacobian at the initial state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum JwSpec {
    /// `{ input_jacobian_times = s }`: `J_w = s J_u(q(0))`.
    InputJacobianTimes {
        /// The factor s.
        input_jacobian_times: f64,
    },
    /// A number (times I), a diagonal or rows.
    Matrix(MatrixSpec),
}

/// Which velocity the joint-damping blocks of a closed-chain controller use.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DampingVelocitySpec {
    /// The controller's own velocity `T qdot_r` (default).
    #[default]
    Controller,
    /// The measured velocities of every coordinate (departure EST-D4).
    Measured,
}

/// `[controller]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSection {
    /// Coriolis factorisation of the compensation and of `J_p`.
    #[serde(default)]
    pub factorisation: FactorisationSpec,
    /// Forward-difference step of `factorisation = "reference"` (s); default the plant step.
    pub fd_step: Option<f64>,
    /// K1 (1/s): number (times I), diagonal or rows.
    pub k1: MatrixSpec,
    /// K2.
    pub k2: MatrixSpec,
    /// K3.
    pub k3: MatrixSpec,
    /// c1 >= 2.
    pub c1: f64,
    /// c2 in (0, 2]; default 2.
    pub c2: Option<f64>,
    /// J_w.
    pub jw: JwSpec,
    /// `Gamma^-1` over all parameters; alternatively each block gives its `gamma_inv`.
    pub gamma_inv: Option<MatrixSpec>,
    /// Closed chains: the velocity of the damping blocks.
    #[serde(default)]
    pub damping_velocity: DampingVelocitySpec,
}

/// The kind of a feedback variant.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FeedbackKind {
    /// `u_b = -c1 (J_w^T J_w + K2) xi` (paper Eq. 15c).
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
    /// SMC switching gains K_S (one per controlled coordinate).
    pub switching_gain: Option<Vec<f64>>,
    /// SMC sharpness c_S.
    pub sharpness: Option<f64>,
}

/// Amplitudes of a signal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum AmplitudeSpec {
    /// Drawn from a seeded ChaCha8 stream as `base (U - 1/2)`.
    Seeded {
        /// Amplitude base.
        base: f64,
        /// Rows (default: the rows the signal drives).
        dims: Option<usize>,
        /// A fixed seed (default: the scenario seed plus the signal's `seed_offset`).
        seed: Option<u64>,
    },
    /// Drawn from MATLAB's start-up stream after `skip` draws.
    MatlabStream {
        /// Amplitude base.
        base: f64,
        /// Rows (default: the rows the signal drives).
        dims: Option<usize>,
        /// Draws to skip first.
        #[serde(default)]
        skip: u64,
    },
    /// Explicit amplitudes, one row per dimension, one entry per frequency.
    Explicit {
        /// Sine amplitudes.
        sine: Vec<Vec<f64>>,
        /// Cosine amplitudes.
        cosine: Vec<Vec<f64>>,
    },
}

/// A multi-harmonic signal `sum_k A sin(w_k t) + B cos(w_k t)`, scaled and offset per row.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SignalSection {
    /// Frequencies.
    pub frequencies: FrequencyConfig,
    /// Amplitudes.
    pub amplitudes: AmplitudeSpec,
    /// Added to the scenario seed for seeded amplitudes (default 0).
    pub seed_offset: Option<u64>,
    /// Per-row scale (default 1).
    pub scale: Option<Vec<f64>>,
    /// Per-row offset added to the value (default 0).
    pub offset: Option<Vec<f64>>,
}

/// `[estimator]`: the wrist-identification filter and its sensors.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EstimatorSection {
    /// `wrist_identification` (the only kind).
    pub kind: String,
    /// Plant frame of the IMU on the forearm side (frame A).
    pub forearm_imu: String,
    /// Plant frame of the IMU on the hand side (frame B).
    pub hand_imu: String,
    /// Plant frame at the wrist centre on the forearm side (used for the true geometry).
    pub wrist_base: String,
    /// The wrist coordinates the filter estimates.
    pub coordinates: WristCoordinateNames,
    /// Where the identified geometry goes in the controller's model.
    pub controller_model: EstimatorModelSection,
    /// Smallest change of the identified geometry that moves the controller's model (m, rad).
    pub geometry_tolerance: Option<f64>,
    /// The value of `c_w` in the controller's coupling row.
    #[serde(default)]
    pub coupling_gain: CouplingGainSpec,
    /// How the measurement noise is sampled during the run.
    #[serde(default)]
    pub noise_sampling: NoiseSamplingSpec,
    /// Covariance overrides.
    #[serde(default)]
    pub covariances: CovarianceSection,
    /// Measurement noise: displacement (3 rows, m) then orientation (3 rows, rad).
    #[serde(default)]
    pub noise: Vec<SignalSection>,
}

/// Names of the three wrist coordinates.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WristCoordinateNames {
    /// Radial-ulnar deviation.
    pub rud: String,
    /// Flexion-extension.
    pub fe: String,
    /// Supination-pronation.
    pub sp: String,
}

/// `[estimator.controller_model]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EstimatorModelSection {
    /// Body whose joint frame is placed at (`mu0`, `d0`) in the forearm-IMU frame.
    pub base_body: String,
    /// Frames placed like the base body.
    #[serde(default)]
    pub base_frames: Vec<String>,
    /// Body whose joint frame is moved to `d1` (its rotation kept).
    pub hand_body: String,
    /// Frames moved to `d1` (their rotation kept).
    #[serde(default)]
    pub hand_frames: Vec<String>,
    /// A joint constraint of the controller's model replaced by the identified coupling
    /// (supplement Eq. 25 with the filter's `c_w`).
    pub coupling_constraint: Option<String>,
}

/// The `c_w` of the controller's coupling row.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CouplingGainSpec {
    /// The filter's estimate (default).
    #[default]
    Estimate,
    /// The filter step (departure EST-D3).
    FilterStep,
}

/// How the estimator's measurement noise is sampled in the run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NoiseSamplingSpec {
    /// The sample of the run's own time (default).
    #[default]
    Running,
    /// One sample, at the end of the warm-up's noise record, at every step (departure EST-D2).
    Frozen,
}

/// `[estimator.covariances]`: numbers (times I), diagonals or rows; unset ones keep the
/// filter's defaults.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CovarianceSection {
    /// Initial state covariance (17 x 17).
    pub p0: Option<MatrixSpec>,
    /// Input noise (7 x 7).
    pub q: Option<MatrixSpec>,
    /// Measurement-model noise (7 x 7).
    pub r: Option<MatrixSpec>,
    /// Base process noise (17 x 17).
    pub q_base: Option<MatrixSpec>,
    /// Base residual noise (8 x 8).
    pub r_base: Option<MatrixSpec>,
}

/// `[warmup]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WarmupSection {
    /// Length (s).
    pub duration_s: f64,
    /// Who moves the plant: `computed_torque_user` (the wearer tracks the reference with a
    /// computed-torque law on the true model through the user torques; motors off).
    pub driver: String,
    /// The estimator's noise is read at `t + noise_time_offset_s` (default 0).
    pub noise_time_offset_s: Option<f64>,
}

/// `[output]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSection {
    /// Write every k-th sample to `timeseries.csv` (default 1).
    #[serde(default = "default_stride")]
    pub csv_stride: usize,
    /// Period of the `J_p` snapshots kept for identifiability analyses (s; 0: none).
    #[serde(default)]
    pub regressor_every_s: f64,
}

fn default_stride() -> usize {
    1
}

impl Default for OutputSection {
    fn default() -> Self {
        Self {
            csv_stride: 1,
            regressor_every_s: 0.0,
        }
    }
}

/// `[metrics]`: windows of the generic figures of merit.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MetricsSection {
    /// RMS windows (s; default the whole run).
    pub windows: Option<Vec<[f64; 2]>>,
    /// Times at which parameter errors are tabulated (s; default the end).
    pub sample_times_s: Option<Vec<f64>>,
    /// Cutoff of the chattering measure (Hz; default none).
    pub chatter_cutoff_hz: Option<f64>,
}
