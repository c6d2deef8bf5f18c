//! The compiled scenario: an immutable, checked description of one closed-loop experiment
//! (models loaded, names resolved to indices, gains validated, signals built). The runner
//! reads nothing else; every check happened before it starts.

use std::path::PathBuf;

use iorac_control::supervisor::SupervisorConfig;
use iorac_control::{AdaptationConfig, DampingVelocity, Feedback, Gains, ParameterBlock};
use iorac_dynamics::model_file::ModelFile;
use iorac_dynamics::{ConstrainedDynamicsSettings, ConstraintSet, Factorisation, Model, Reduction};
use iorac_estimation::wki::{WkiSettings, WristGeometry};
use nalgebra::{DMatrix, Vector3};

use super::file::{CouplingGainSpec, NoiseSamplingSpec, ScenarioFile, SensorFaultKind};
use super::location::SourceText;
use crate::signals::MultiSine;

/// Sample grid of a run: plant step `h = 1 / sim_rate_hz`, controller every `control_every`
/// plant steps (at the 1-based samples n = k, 2k, ...), `samples` samples.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Timing {
    /// Plant rate (Hz).
    pub sim_rate_hz: f64,
    /// Controller rate (Hz).
    pub control_rate_hz: f64,
    /// Span (s).
    pub duration_s: f64,
    /// Plant step h (s).
    pub step: f64,
    /// Plant steps per control period.
    pub control_every: usize,
    /// Samples `round(duration / h) + 1`.
    pub samples: usize,
}

impl Timing {
    /// Time `t_n = (n - 1) / sim_rate_hz` of the 1-based sample `n` (one rounding).
    pub fn time_of(&self, n: usize) -> f64 {
        (n as f64 - 1.0) / self.sim_rate_hz
    }
    /// Control period (s).
    pub fn control_period(&self) -> f64 {
        self.control_every as f64 * self.step
    }
}

/// A loop closure of a model: its constraints and the reduction to independent coordinates.
#[derive(Clone, Debug)]
pub struct Closure {
    /// The constraint set.
    pub constraints: ConstraintSet,
    /// The reduction (independent coordinates, paper Eq. 23).
    pub reduction: Reduction,
}

/// A torque of the wearer about an axis fixed in a frame, acting on the body of another frame.
#[derive(Clone, Debug, PartialEq)]
pub struct UserTorque {
    /// Name.
    pub name: String,
    /// Frame on the body the torque acts on.
    pub body_frame: usize,
    /// Frame of the axis.
    pub axis_frame: usize,
    /// Unit axis in `axis_frame`.
    pub axis: Vector3<f64>,
}

/// The simulated true system.
#[derive(Clone, Debug)]
pub struct PlantDescription {
    /// Model file (resolved path).
    pub source: PathBuf,
    /// The model.
    pub model: Model,
    /// Closure and reduction (closed chains).
    pub closure: Option<Closure>,
    /// Constrained-dynamics settings (closed chains).
    pub settings: ConstrainedDynamicsSettings,
    /// Motor input Jacobian `J_u` (motors x coordinates; generalized force `J_u^T u`).
    pub motor_jacobian: DMatrix<f64>,
    /// Names of the motors (joint names, or `u1..` for a matrix `J_u`).
    pub motor_names: Vec<String>,
    /// The wearer's torques.
    pub user_torques: Vec<UserTorque>,
    /// Initial state `x(0) = (q, qdot)` (2 n).
    pub initial_state: Vec<f64>,
}

impl PlantDescription {
    /// Number of coordinates.
    pub fn nq(&self) -> usize {
        self.model.nq()
    }
    /// Number of motors.
    pub fn nu(&self) -> usize {
        self.motor_jacobian.nrows()
    }
}

/// The Coriolis form the controller compensates with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CoriolisForm {
    /// A skew-consistent factorisation (the regressor uses the same).
    Exact(Factorisation),
    /// The authors' forward-difference form with this step (departure ARM-D3).
    Reference {
        /// Forward-difference step (s).
        fd_step: f64,
    },
}

/// `J_w` as given: a matrix, or a multiple of `J_u` at the initial state.
#[derive(Clone, Debug, PartialEq)]
pub enum JwRule {
    /// This matrix.
    Matrix(DMatrix<f64>),
    /// `s J_u(q(0))` (for closed chains, the reduced `J_u,r = J_u T` at the initial state).
    InputJacobianTimes(f64),
}

/// A feedback variant ready to run.
#[derive(Clone, Debug, PartialEq)]
pub struct FeedbackVariant {
    /// Run name.
    pub name: String,
    /// The feedback law.
    pub feedback: Feedback,
    /// The parameter update's options (the paper's plain law unless the scenario says).
    pub adaptation: AdaptationConfig,
}

/// A fault of the controller's measurement injected on `[start_s, end_s)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorFault {
    /// What happens.
    pub kind: SensorFaultKind,
    /// Start (s).
    pub start_s: f64,
    /// End (s).
    pub end_s: f64,
    /// The controlled coordinate that reads NaN (index into the controlled coordinates).
    pub coordinate: usize,
}

impl SensorFault {
    /// Whether the fault is active at time `t`.
    pub fn active(&self, t: f64) -> bool {
        t >= self.start_s && t < self.end_s
    }
}

/// The controller side: model, blocks, gains and variants.
#[derive(Clone, Debug)]
pub struct ControllerDescription {
    /// Model file (resolved path).
    pub source: PathBuf,
    /// The controller's model.
    pub model: Model,
    /// The model description it was built from (TOML models; closed chains rebuild their
    /// constraints from it for every run).
    pub model_file: Option<ModelFile>,
    /// The controller model's closure (closed chains).
    pub closure: Option<Closure>,
    /// Uncertain-parameter blocks on `model`.
    pub blocks: Vec<ParameterBlock>,
    /// Coriolis form.
    pub coriolis: CoriolisForm,
    /// Gains with `J_w` placeholder (see `jw`).
    pub gains: Gains,
    /// The rule for `J_w`.
    pub jw: JwRule,
    /// Feedback variants.
    pub variants: Vec<FeedbackVariant>,
    /// Parameter names (block order).
    pub parameter_names: Vec<String>,
    /// True parameter values (NaN where not given).
    pub p_true: Vec<f64>,
    /// Initial estimate.
    pub p_hat0: Vec<f64>,
    /// Adaptation mask.
    pub adapt: Vec<bool>,
    /// Controlled coordinates (indices into the model's `q`): every joint of a tree, the
    /// independent coordinates of a closed chain.
    pub controlled: Vec<usize>,
    /// Velocity of the damping blocks of a closed chain.
    pub damping_velocity: DampingVelocity,
    /// The safety supervisor between the controller and the motors (one channel per motor).
    pub supervisor: Option<SupervisorConfig>,
}

impl ControllerDescription {
    /// Number of controlled coordinates.
    pub fn n_controlled(&self) -> usize {
        self.controlled.len()
    }
    /// Number of uncertain parameters.
    pub fn np(&self) -> usize {
        self.p_hat0.len()
    }
}

/// Where the identified wrist geometry goes in the controller's model (indices).
#[derive(Clone, Debug, PartialEq)]
pub struct GeometryTargets {
    /// Body placed at (`mu0`, `d0`) in the forearm-IMU frame.
    pub base_body: usize,
    /// Frames placed like it.
    pub base_frames: Vec<usize>,
    /// Body moved to `d1`.
    pub hand_body: usize,
    /// Frames moved to `d1`.
    pub hand_frames: Vec<usize>,
    /// Placement of the forearm-IMU frame in the base body's parent (from the model).
    pub imu_in_parent: iorac_dynamics::Pose,
}

/// The wrist-identification estimator.
#[derive(Clone, Debug)]
pub struct EstimatorDescription {
    /// Filter settings (initial state, covariances, parameters).
    pub settings: WkiSettings,
    /// Plant frame of IMU A (forearm).
    pub forearm_imu: usize,
    /// Plant frame of IMU B (hand).
    pub hand_imu: usize,
    /// Wrist coordinates `[rud, fe, sp]` (the plant and the controller have the same).
    pub coordinates: [usize; 3],
    /// The plant's true geometry (for the identification quality).
    pub truth: WristGeometry,
    /// Controller-model targets of the identified geometry.
    pub targets: GeometryTargets,
    /// Joint constraint of the controller's model replaced by the identified coupling.
    pub coupling_constraint: Option<String>,
    /// `c_w` of the coupling row.
    pub coupling_gain: CouplingGainSpec,
    /// Noise sampling in the run.
    pub noise_sampling: NoiseSamplingSpec,
    /// Measurement noise signals; their rows concatenate to 6 (displacement, orientation).
    pub noise: Vec<MultiSine>,
    /// Smallest geometry change that moves the controller's model.
    pub geometry_tolerance: f64,
}

/// The warm-up phase.
#[derive(Clone, Debug, PartialEq)]
pub struct WarmupDescription {
    /// Samples of the phase.
    pub samples: usize,
    /// Noise time offset (s).
    pub noise_time_offset_s: f64,
}

/// The signals.
#[derive(Clone, Debug)]
pub struct Signals {
    /// Reference of the controlled coordinates.
    pub reference: MultiSine,
    /// Torque added to each motor command.
    pub disturbance: Option<MultiSine>,
    /// The wearer's torques.
    pub user_torque: Option<MultiSine>,
    /// Seeds actually used, by signal name (`None`: explicit amplitudes).
    pub seeds: Vec<(String, Option<u64>)>,
}

/// Settings of the generic figures of merit.
#[derive(Clone, Debug, PartialEq)]
pub struct MetricSettings {
    /// RMS windows (s).
    pub windows: Vec<[f64; 2]>,
    /// Parameter-error table times (s).
    pub sample_times_s: Vec<f64>,
    /// Chattering cutoff (Hz).
    pub chatter_cutoff_hz: Option<f64>,
}

/// Output settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OutputSettings {
    /// CSV stride.
    pub csv_stride: usize,
    /// Control instants between `J_p` snapshots (0: none).
    pub snapshot_every: usize,
}

/// A compiled scenario (module doc).
#[derive(Clone, Debug)]
pub struct RunDescription {
    /// The scenario file.
    pub path: PathBuf,
    /// Its text (for locations of keys read by later stages).
    pub source: SourceText,
    /// The document as read.
    pub file: ScenarioFile,
    /// The base seed.
    pub seed: u64,
    /// Sample grid.
    pub timing: Timing,
    /// The true system.
    pub plant: PlantDescription,
    /// The controller.
    pub controller: ControllerDescription,
    /// Signals.
    pub signals: Signals,
    /// Estimator.
    pub estimator: Option<EstimatorDescription>,
    /// Warm-up.
    pub warmup: Option<WarmupDescription>,
    /// Outputs.
    pub output: OutputSettings,
    /// Generic figures of merit.
    pub metrics: MetricSettings,
    /// Injected sensor faults.
    pub sensor_faults: Vec<SensorFault>,
    /// Warnings of the model loaders (e.g. a non-physical inertia loaded on request).
    pub warnings: Vec<String>,
}

impl RunDescription {
    /// Scenario name.
    pub fn name(&self) -> &str {
        &self.file.name
    }
    /// Names of the controlled coordinates (joint names).
    pub fn controlled_names(&self) -> Vec<String> {
        let names = self.plant.model.coordinate_names();
        self.controller
            .controlled
            .iter()
            .map(|&c| names[c].clone())
            .collect()
    }
}
