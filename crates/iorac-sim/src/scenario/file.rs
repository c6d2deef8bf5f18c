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
    /// A safety supervisor between the controller and the motors (default none, the paper).
    pub supervisor: Option<SupervisorSection>,
    /// Sensor faults injected into the controller's measurement (tests of the supervisor).
    #[serde(default)]
    pub sensor_faults: Vec<SensorFaultSection>,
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
    /// This block's adaptation law (default: `controller.adaptation.law`, else `gradient`).
    pub law: Option<LawSpec>,
    /// The gain gamma of the natural law (`law = "natural"`, rigid bodies).
    pub natural_gain: Option<f64>,
    /// The physical set of the projection law (default the plain set of the block's kind).
    pub set: Option<BlockSetSection>,
}

/// The adaptation law of a parameter block.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LawSpec {
    /// Paper Eq. (14b), unconstrained (default).
    #[default]
    Gradient,
    /// Eq. (14b) followed by the Gamma-metric projection onto the block's physical set.
    Projection,
    /// The natural log-det law of a rigid body (its pseudo-inertia stays positive definite).
    Natural,
}

/// A box `lower <= x <= upper`, entry by entry.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxSpec {
    /// Lower bounds.
    pub lower: Vec<f64>,
    /// Upper bounds.
    pub upper: Vec<f64>,
}

/// An ellipsoid `{x : |diag(semi_axes)^-1 (x - centre)| <= 1}` in body axes (m).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EllipsoidSpec {
    /// Centre (3, m).
    pub centre: Vec<f64>,
    /// Semi-axes along the body axes (3, m, > 0).
    pub semi_axes: Vec<f64>,
}

/// The region holding all of a rigid body's mass.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum MassRegionSpec {
    /// An ellipsoid (an exact condition on the pseudo-inertia).
    Ellipsoid(EllipsoidSpec),
    /// A box (three slab conditions: necessary, not sufficient).
    Box(BoxSpec),
}

/// `[blocks.set]`: the physical set a projected block is kept in. Which keys apply depends
/// on the block's kind (body blocks: `minimum_mass`, `centre_of_mass`, rigid bodies also
/// `mass_region`; damping: `maximum`; BMFLC: `lower`, `upper`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BlockSetSection {
    /// Smallest admissible mass (kg, >= 0; default 0).
    pub minimum_mass: Option<f64>,
    /// A box for the centre of mass in body axes (3 + 3, m).
    pub centre_of_mass: Option<BoxSpec>,
    /// Rigid bodies: a region holding all the mass.
    pub mass_region: Option<MassRegionSpec>,
    /// Damping blocks: upper bounds `d_k <= maximum[k]` (N m s/rad, one per joint).
    pub maximum: Option<Vec<f64>>,
    /// BMFLC blocks: lower bounds, one per weight.
    pub lower: Option<Vec<f64>>,
    /// BMFLC blocks: upper bounds, one per weight.
    pub upper: Option<Vec<f64>>,
}

/// Leakage of the update towards a prior estimate.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum LeakageSpec {
    /// No leakage (the paper).
    None,
    /// sigma-modification `-sigma (p_hat - p_0)` (sigma in 1/s, > 0).
    Sigma {
        /// sigma (1/s).
        sigma: f64,
    },
    /// e-modification `-nu |xi| (p_hat - p_0)` (nu in 1/rad, > 0).
    E {
        /// nu (1/rad).
        nu: f64,
    },
}

/// The prior estimate `p_0` the leakage pulls towards.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum PriorSpec {
    /// `"initial"` (the initial estimate, default) or `"zero"`.
    Named(PriorName),
    /// Explicit values, one per parameter.
    Values(Vec<f64>),
}

/// A named prior.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PriorName {
    /// The initial estimate `p_hat0`.
    Initial,
    /// Zero.
    Zero,
}

/// What the update does while the supervisor limits a joint's command.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AntiWindupSpec {
    /// Adapt as if nothing were limited (default).
    #[default]
    Off,
    /// Freeze the estimate while any joint is limited.
    Pause,
    /// Drop the limited joints' components of `xi` from the update.
    ExcludeLimitedJoints,
}

/// `[controller.adaptation]` (and a variant's `adaptation` override): options of the update.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdaptationSection {
    /// The law of every block (a variant's `law` overrides the blocks' own `law`; here it is
    /// the default of blocks without one).
    pub law: Option<LawSpec>,
    /// Leakage (default none).
    pub leakage: Option<LeakageSpec>,
    /// Prior of the leakage (default `"initial"`).
    pub prior: Option<PriorSpec>,
    /// Dead-zone width on `|xi|` (rad/s, > 0; default none).
    pub dead_zone: Option<f64>,
    /// Anti-windup while the supervisor limits a command (default `"off"`).
    pub anti_windup: Option<AntiWindupSpec>,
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
    /// Options of the parameter update (default the paper's plain law).
    pub adaptation: Option<AdaptationSection>,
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
    /// This variant's adaptation options: each key given replaces `controller.adaptation`'s,
    /// and `law` replaces every block's law.
    pub adaptation: Option<AdaptationSection>,
}

/// A value per motor: one number for every motor or a list (one per motor).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum PerMotor {
    /// The same for every motor.
    All(f64),
    /// One per motor, in `[actuation]` order.
    Each(Vec<f64>),
}

/// The supervisor's safe state.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SafeStateSpec {
    /// Zero torque (default).
    #[default]
    ZeroTorque,
    /// A damping brake `-brake_damping qdot`.
    DampingBrake,
    /// Hold the position at entry: `-hold_stiffness (q - q_hold) - brake_damping qdot`.
    Hold,
}

/// When the supervisor leaves the safe state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum RecoverySpec {
    /// `"latch"`: never (default).
    Latch(LatchName),
    /// `{ after_valid_periods = n }`: after n >= 1 consecutive valid control periods.
    AfterValidPeriods {
        /// n.
        after_valid_periods: u32,
    },
}

/// The word `latch`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LatchName {
    /// Latch.
    Latch,
}

/// `[supervisor]`: limits per motor (from the controller model's joint limits, e.g. the URDF
/// `<limit>`, overridden here), the watchdog and the safe state.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SupervisorSection {
    /// Take effort, velocity and range limits from the controller model's joint limits
    /// (default true).
    pub limits_from_model: Option<bool>,
    /// The soft range is the joint range shrunk by this margin on each side (rad or m, >= 0;
    /// default 0).
    pub soft_margin: Option<f64>,
    /// `|u| <= torque_limit` (N m); replaces the model's effort limit.
    pub torque_limit: Option<PerMotor>,
    /// `|du/dt| <= torque_rate_limit` (N m/s).
    pub torque_rate_limit: Option<PerMotor>,
    /// `|qdot| <= velocity_limit` (rad/s); replaces the model's velocity limit.
    pub velocity_limit: Option<PerMotor>,
    /// `k_position` (1/s) of the soft range: allowed velocity per rad of distance to it.
    pub position_gain: Option<PerMotor>,
    /// `k_velocity` (N m s/rad): torque per rad/s of velocity beyond its bound.
    pub velocity_gain: Option<PerMotor>,
    /// Damping of the brake and hold safe states (N m s/rad; default 0).
    pub brake_damping: Option<PerMotor>,
    /// Stiffness of the hold safe state (N m/rad; default 0).
    pub hold_stiffness: Option<PerMotor>,
    /// The safe state (default `"zero_torque"`).
    #[serde(default)]
    pub safe_state: SafeStateSpec,
    /// Leaving the safe state (default `"latch"`).
    pub recovery: Option<RecoverySpec>,
    /// Largest accepted measurement age (s, >= 0; default not checked).
    pub max_measurement_age_s: Option<f64>,
    /// Whether time must advance from one control period to the next (default true).
    pub require_time_advance: Option<bool>,
    /// Closed chains: largest accepted constraint residual (default not checked).
    pub max_constraint_residual: Option<f64>,
    /// Per-motor overrides.
    #[serde(default)]
    pub joints: Vec<SupervisorJointSection>,
}

/// One `[[supervisor.joints]]` entry: limits of one motor, replacing the others.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SupervisorJointSection {
    /// The motor (its name in `[actuation]`: the joint name, or `u1`, `u2`, ...).
    pub motor: String,
    /// Lower end of the joint range (rad or m).
    pub lower: Option<f64>,
    /// Upper end of the joint range.
    pub upper: Option<f64>,
    /// Torque limit (N m).
    pub torque_limit: Option<f64>,
    /// Torque-rate limit (N m/s).
    pub torque_rate_limit: Option<f64>,
    /// Velocity limit (rad/s).
    pub velocity_limit: Option<f64>,
}

/// The kind of an injected sensor fault.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SensorFaultKind {
    /// The coordinate's position reads NaN.
    NonFinite,
    /// The measurement stops updating: the controller receives the last value before the
    /// fault, with its time stamp (a stale measurement).
    Frozen,
}

/// One `[[sensor_faults]]` entry: a fault of the controller's measurement on `[start_s,
/// end_s)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorFaultSection {
    /// What happens.
    pub kind: SensorFaultKind,
    /// Start (s).
    pub start_s: f64,
    /// End (s), > start.
    pub end_s: f64,
    /// `non_finite`: the controlled coordinate that reads NaN (default the first).
    pub coordinate: Option<String>,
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
