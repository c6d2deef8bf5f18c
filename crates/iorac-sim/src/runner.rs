//! The multi-rate closed loop of any scenario: RK4 plant at the sim rate with its inputs
//! held over each step, controller at the control rate on the 1-based samples n = k, 2k, ...
//! (k = sim rate / control rate; t = (n - 1) h), its motor command held (zero-order hold)
//! until the next control instant and zero before the first one, the disturbance added to
//! the motor command and the wearer's torques applied at every plant step.
//!
//! Per sample n = 1 ... N (t_n = (n - 1) / sim rate):
//! 1. signals at t_n: reference `r, rdot, rddot`, disturbance `w`, user torques;
//! 2. if n is a control instant: the estimator (if any) steps on the IMU measurement of the
//!    current state plus the noise sample, then the controller steps with the estimates it
//!    had (`p_hat` is updated after the torque is computed);
//! 3. record row n: shared `t, r, rdot, [w], [u_user]`, then `q, qdot` (the state at t_n,
//!    before step n), `[q_hat, qdot_hat]` (what the estimator gave the controller),
//!    `p_hat` (the estimate used at t_n, before its update), `u, u_b` (the held motor
//!    torque applied during step n and the feedback part of the controller's last command),
//!    with a supervisor `[u_cmd, sup.flags, sup.safe_state, sup.fault]` (the controller's
//!    command before the supervisor; per motor the interventions of the period as a bit
//!    mask: 1 torque saturation, 2 torque rate, 4 position limit, 8 velocity limit,
//!    16 non-finite measurement, 32 non-finite command; 1 in the safe state; the fault
//!    detected in the period, 0 none, else 1 + its index in [`fault_names`]),
//!    `[residual]` (closed chains), `[est.*]` (estimator quality when the plant's geometry is
//!    known);
//! 4. if n < N: one RK4 step of the plant with the held inputs.
//!
//! Injected sensor faults (`[[sensor_faults]]`) act on what the controller receives at a
//! control instant: a `non_finite` fault sets a controlled coordinate's position (and its
//! estimate) to NaN, a `frozen` fault repeats the last measurement before the fault with its
//! time stamp.
//!
//! A warm-up phase (see [`crate::warmup`]) runs first when the scenario has one.
//! [`Simulation::new`] allocates everything; [`Simulation::run`] allocates nothing (a run
//! longer than the recorder's resident budget writes its later rows to a spill file, with
//! one allocation at the first spill).

use iorac_control::supervisor::{Fault, JointIntervention, SupervisorStatus};
use iorac_control::{ControlError, ControlOutput, Reference};
use iorac_dynamics::DynamicsError;
use nalgebra::{DMatrix, DVector};

use crate::control_stage::{ControlStage, Sensed};
use crate::error::SimError;
use crate::integrate::Rk4;
use crate::recorder::Recorder;
use crate::safety_report::{AdaptationCounts, SupervisorCounts};
use crate::scenario::description::RunDescription;
use crate::scenario::file::SensorFaultKind;
use crate::sim_plant::{PlantError, SimulatedPlant};
use crate::warmup::WarmupCache;
use crate::wrist_estimator::{
    EstimatorError, FilterState, IdentificationQuality, WristEstimate, WristEstimator,
};

/// Errors of a closed-loop run: what failed, in which phase, at which time.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The controller failed (e.g. a non-finite state).
    #[error("{phase} at t = {t} s: controller: {source}")]
    Control {
        /// "run 'name'" or "warm-up".
        phase: String,
        /// Time of the failure (s).
        t: f64,
        /// The control crate's error.
        #[source]
        source: Box<ControlError>,
    },
    /// The plant failed (e.g. a non-finite state after divergence).
    #[error("{phase} at t = {t} s: plant: {source}")]
    Plant {
        /// Phase.
        phase: String,
        /// Time (s).
        t: f64,
        /// The error.
        #[source]
        source: Box<PlantError>,
    },
    /// The estimator failed.
    #[error("{phase} at t = {t} s: {source}")]
    Estimator {
        /// Phase.
        phase: String,
        /// Time (s).
        t: f64,
        /// The error.
        #[source]
        source: Box<EstimatorError>,
    },
    /// A simulator building block failed.
    #[error(transparent)]
    Sim(Box<SimError>),
    /// The run could not be set up.
    #[error("{message}")]
    Setup {
        /// What went wrong.
        message: String,
    },
}

impl RunError {
    /// The time of the failure (s), if it happened during a phase.
    pub fn time(&self) -> Option<f64> {
        match self {
            Self::Control { t, .. } | Self::Plant { t, .. } | Self::Estimator { t, .. } => Some(*t),
            Self::Sim(_) | Self::Setup { .. } => None,
        }
    }

    /// The usual cause of a run that failed part-way, in the user's terms.
    pub fn hint(&self) -> Option<&'static str> {
        let diverging = "the closed loop diverged; usual causes: an adaptation gain (controller.gamma_inv) too large for the excitation, feedback gains (controller.k1, k2, c1) too small for the plant, or a controller model far from the plant";
        match self {
            Self::Control { source, .. } => match source.as_ref() {
                ControlError::NonFinite { .. } => Some(diverging),
                ControlError::Dynamics(_) => Some(diverging),
                _ => None,
            },
            Self::Plant { .. } => Some(diverging),
            Self::Estimator { .. } => Some("the estimator failed; usual causes: covariances ([estimator.covariances]) that do not match the noise, or a wrist pose near the Euler singularity"),
            Self::Sim(_) | Self::Setup { .. } => None,
        }
    }

    pub(crate) fn plant(phase: &str, t: f64, source: PlantError) -> Self {
        Self::Plant {
            phase: phase.to_string(),
            t,
            source: Box::new(source),
        }
    }
    pub(crate) fn estimator(phase: &str, t: f64, source: EstimatorError) -> Self {
        Self::Estimator {
            phase: phase.to_string(),
            t,
            source: Box::new(source),
        }
    }
    fn control(phase: &str, t: f64, source: ControlError) -> Self {
        Self::Control {
            phase: phase.to_string(),
            t,
            source: Box::new(source),
        }
    }
}

impl From<SimError> for RunError {
    fn from(e: SimError) -> Self {
        RunError::Sim(Box::new(e))
    }
}

/// Something that watches the controller at every control instant (tests, monitors).
pub trait ControlObserver {
    /// Called after the controller step at the 1-based sample `n` (time `t`), with the
    /// controlled coordinates and rates the controller used, the step's outputs (computed
    /// with the estimates before the update) and the updated estimate `p_hat_next`. Must not
    /// allocate if the run is to stay allocation-free.
    fn control_instant(
        &mut self,
        n: usize,
        t: f64,
        q: &[f64],
        qdot: &[f64],
        output: &ControlOutput,
        p_hat_next: &DVector<f64>,
    );
}

/// Snapshots of the parameter Jacobian `J_p` (n_p x n_q) at regular control instants.
#[derive(Clone, Debug, PartialEq)]
pub struct RegressorSnapshots {
    /// Times of the snapshots (s).
    pub times: Vec<f64>,
    /// The matrices, column-major one after the other (`n_p * n_q` values each).
    pub values: Vec<f64>,
    /// Rows of each matrix (parameters).
    pub np: usize,
    /// Columns of each matrix (controlled coordinates).
    pub nq: usize,
}

impl RegressorSnapshots {
    /// Number of snapshots.
    pub fn len(&self) -> usize {
        self.times.len()
    }
    /// Whether there is no snapshot.
    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }
    /// The stacked transposes `[J_p(t_1)^T; J_p(t_2)^T; ...]` (n_q K x n_p): each block row
    /// maps the parameters to torques, `J_p^T p`.
    pub fn stacked_transposes(&self) -> DMatrix<f64> {
        let (np, nq) = (self.np, self.nq);
        let k = self.len();
        DMatrix::from_fn(nq * k, np, |row, col| {
            let (s, j) = (row / nq, row % nq);
            self.values[s * np * nq + j * np + col]
        })
    }
}

/// The record of one closed-loop run.
#[derive(Debug)]
pub struct RunOutput {
    /// Run (feedback variant) name.
    pub name: String,
    /// Every sample: see [`RecordLayout`].
    pub recorder: Recorder,
    /// `J_p` snapshots (every `output.regressor_every_s`).
    pub regressors: RegressorSnapshots,
    /// Estimator quality at the end of the warm-up.
    pub quality_after_warmup: Option<IdentificationQuality>,
    /// Estimator quality at the end of the run.
    pub quality_after_run: Option<IdentificationQuality>,
    /// How often the controller's model followed a new identified geometry.
    pub geometry_updates: usize,
    /// The estimates after the last update.
    pub final_estimates: Vec<f64>,
    /// Why the run ended before its last sample (the record holds the samples before).
    pub failure: Option<RunFailure>,
    /// The supervisor's counters (scenarios with a `[supervisor]`).
    pub supervisor: Option<SupervisorCounts>,
    /// The parameter update's counters (variants with adaptation options).
    pub adaptation: Option<AdaptationCounts>,
}

/// Fault names in the order of the `sup.fault` codes (code = 1 + index).
pub fn fault_names() -> Vec<&'static str> {
    Fault::ALL.iter().map(|f| f.name()).collect()
}

/// The `sup.flags` bit mask of channel `c` (runner module doc).
fn intervention_mask(status: &SupervisorStatus, c: usize) -> f64 {
    JointIntervention::ALL
        .iter()
        .enumerate()
        .filter(|(_, &k)| status.active(c, k))
        .map(|(bit, _)| (1u32 << bit) as f64)
        .sum()
}

/// The `sup.fault` code of a fault.
fn fault_code(fault: Option<Fault>) -> f64 {
    fault.map_or(0.0, |f| {
        Fault::ALL
            .iter()
            .position(|x| *x == f)
            .map_or(f64::NAN, |i| (i + 1) as f64)
    })
}

/// How a run that ended early failed.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct RunFailure {
    /// Time of the failure (s).
    pub t_s: Option<f64>,
    /// What failed.
    pub message: String,
    /// Its usual cause.
    pub hint: Option<String>,
    /// Samples recorded before it.
    pub samples: usize,
}

impl RunFailure {
    fn of(e: &RunError, samples: usize) -> Self {
        Self {
            t_s: e.time(),
            message: e.to_string(),
            hint: e.hint().map(String::from),
            samples,
        }
    }
}

/// Column names of a run's record and where each group starts.
#[derive(Clone, Debug, PartialEq)]
pub struct RecordLayout {
    /// Column names.
    pub names: Vec<String>,
    /// Number of shared leading columns (`t`, r, rdot, w and u_user when present).
    pub shared: usize,
}

fn push_group(names: &mut Vec<String>, prefix: &str, items: &[String]) {
    for i in items {
        names.push(format!("{prefix}.{i}"));
    }
}

impl RecordLayout {
    /// The layout of the runs of `d` (module doc, step 3).
    pub fn of(d: &RunDescription) -> Self {
        let controlled = d.controlled_names();
        let coordinates = d.plant.model.coordinate_names();
        let mut names = vec!["t".to_string()];
        push_group(&mut names, "r", &controlled);
        push_group(&mut names, "rdot", &controlled);
        if d.signals.disturbance.is_some() {
            push_group(&mut names, "w", &d.plant.motor_names);
        }
        if !d.plant.user_torques.is_empty() {
            let users: Vec<String> = d
                .plant
                .user_torques
                .iter()
                .map(|u| u.name.clone())
                .collect();
            push_group(&mut names, "u_user", &users);
        }
        let shared = names.len();
        push_group(&mut names, "q", &coordinates);
        push_group(&mut names, "qdot", &coordinates);
        if let Some(e) = &d.estimator {
            let est: Vec<String> = e
                .coordinates
                .iter()
                .map(|&c| coordinates[c].clone())
                .collect();
            push_group(&mut names, "q_hat", &est);
            push_group(&mut names, "qdot_hat", &est);
        }
        push_group(&mut names, "p_hat", &d.controller.parameter_names);
        push_group(&mut names, "u", &d.plant.motor_names);
        push_group(&mut names, "u_b", &d.plant.motor_names);
        if d.controller.supervisor.is_some() {
            push_group(&mut names, "u_cmd", &d.plant.motor_names);
            push_group(&mut names, "sup.flags", &d.plant.motor_names);
            names.push("sup.safe_state".into());
            names.push("sup.fault".into());
        }
        if d.plant.closure.is_some() {
            names.push("residual".into());
        }
        if d.estimator.is_some() {
            for s in ["c_w", "d0_error_mm", "d1_error_mm", "mu0_error_deg"] {
                names.push(format!("est.{s}"));
            }
        }
        Self { names, shared }
    }
}

/// One closed-loop run of one feedback variant, preallocated.
pub struct Simulation<'a> {
    description: &'a RunDescription,
    name: String,
    phase: String,
    plant: SimulatedPlant,
    stage: ControlStage,
    estimator: Option<WristEstimator>,
    warmup_quality: Option<IdentificationQuality>,
    frozen_noise: Option<nalgebra::Vector6<f64>>,
    rk4: Rk4,
    x: DVector<f64>,
    motor: Vec<f64>,
    u: Vec<f64>,
    u_b: Vec<f64>,
    w: Vec<f64>,
    user: Vec<f64>,
    r: Vec<f64>,
    rdot: Vec<f64>,
    rddot: Vec<f64>,
    q_hat: [f64; 3],
    qdot_hat: [f64; 3],
    quality: [f64; 4],
    sensed_q: Vec<f64>,
    sensed_qdot: Vec<f64>,
    held: Option<(f64, Option<WristEstimate>)>,
    supervision: Vec<f64>,
    row: Vec<f64>,
    recorder: Recorder,
    regressors: RegressorSnapshots,
}

impl<'a> Simulation<'a> {
    /// Prepares the run of feedback variant `variant` of `description` (allocates the
    /// recorder's resident rows, see [`crate::recorder`]); `warmup` is the estimator's state
    /// after the warm-up.
    pub fn new(
        description: &'a RunDescription,
        variant: usize,
        warmup: Option<&FilterState>,
    ) -> Result<Self, RunError> {
        let c = &description.controller;
        let name = c.variants[variant.min(c.variants.len() - 1)].name.clone();
        let phase = format!("run '{name}'");
        let plant = SimulatedPlant::new(&description.plant, &c.controlled);
        let estimator = match &description.estimator {
            Some(e) => Some(
                WristEstimator::new(e, plant.model(), warmup)
                    .map_err(|source| RunError::estimator(&phase, 0.0, source))?,
            ),
            None => None,
        };
        let start = estimator.as_ref().map(|e| WristEstimate {
            angles: [0.0; 3],
            rates: [0.0; 3],
            geometry: e.geometry(),
            coupling_gain: e.coupling_gain(),
        });
        let stage = ControlStage::new(description, variant, start.as_ref())
            .map_err(|source| RunError::control(&phase, 0.0, source))?;
        let layout = RecordLayout::of(description);
        let timing = &description.timing;
        let recorder = Recorder::with_budget(
            layout.names.iter().cloned(),
            timing.samples,
            crate::recorder::DEFAULT_RESIDENT_BYTES,
        )?;
        let n = plant.nq();
        let m = c.controlled.len();
        let nu = description.plant.nu();
        let np = c.np();
        let controls = timing.samples / timing.control_every;
        let every = description.output.snapshot_every;
        let snapshots = controls.checked_div(every).map_or(0, |k| k + 1);
        let mut frozen_noise = None;
        let mut estimator = estimator;
        if let (Some(e), Some(d)) = (&mut estimator, &description.estimator) {
            if d.noise_sampling == crate::scenario::file::NoiseSamplingSpec::Frozen {
                let end = description
                    .warmup
                    .as_ref()
                    .map_or(0.0, |w| timing.time_of(w.samples) + w.noise_time_offset_s);
                frozen_noise = Some(
                    e.noise_at(end)
                        .map_err(|source| RunError::estimator(&phase, 0.0, source))?,
                );
            }
        }
        Ok(Self {
            description,
            name,
            phase,
            stage,
            estimator,
            warmup_quality: warmup.map(|w| w.quality),
            frozen_noise,
            rk4: Rk4::new(2 * n),
            x: DVector::from_column_slice(&description.plant.initial_state),
            motor: vec![0.0; nu],
            u: vec![0.0; nu],
            u_b: vec![0.0; nu],
            w: vec![0.0; nu],
            user: vec![0.0; description.plant.user_torques.len()],
            r: vec![0.0; m],
            rdot: vec![0.0; m],
            rddot: vec![0.0; m],
            q_hat: [0.0; 3],
            qdot_hat: [0.0; 3],
            quality: [0.0; 4],
            sensed_q: vec![0.0; n],
            sensed_qdot: vec![0.0; n],
            held: None,
            supervision: vec![0.0; 2 * nu + 2],
            row: vec![0.0; layout.names.len()],
            recorder,
            regressors: RegressorSnapshots {
                times: Vec::with_capacity(snapshots),
                values: Vec::with_capacity(snapshots * np * m),
                np,
                nq: m,
            },
            plant,
        })
    }

    /// Runs all samples. `progress(done, total)` is called every 4096 samples and at the
    /// end; `observer` (if any) at every control instant. Allocates nothing.
    pub fn run(
        &mut self,
        mut observer: Option<&mut dyn ControlObserver>,
        progress: &mut dyn FnMut(usize, usize),
    ) -> Result<(), RunError> {
        let d = self.description;
        let timing = d.timing;
        let n = self.plant.nq();
        let h = timing.step;
        let total = timing.samples;
        let mut controls = 0usize;
        let every = d.output.snapshot_every;
        for k in 1..=total {
            let t = timing.time_of(k);
            d.signals
                .reference
                .eval(t, &mut self.r, &mut self.rdot, &mut self.rddot)?;
            if let Some(s) = &d.signals.disturbance {
                s.eval_value(t, &mut self.w)?;
            }
            if let Some(s) = &d.signals.user_torque {
                s.eval_value(t, &mut self.user)?;
            }
            // Row part before the control instant: p_hat is the estimate used at t_n.
            let row = &mut self.row;
            let mut at = 0;
            let mut put = |values: &[f64], at: &mut usize| {
                row[*at..*at + values.len()].copy_from_slice(values);
                *at += values.len();
            };
            put(&[t], &mut at);
            put(&self.r, &mut at);
            put(&self.rdot, &mut at);
            if d.signals.disturbance.is_some() {
                put(&self.w, &mut at);
            }
            if !self.user.is_empty() {
                put(&self.user, &mut at);
            }
            put(self.x.as_slice(), &mut at);
            let estimate_at = at;
            if self.estimator.is_some() {
                at += 6;
            }
            put(self.stage.controller().p_hat().as_slice(), &mut at);
            let residual = match d.plant.closure {
                Some(_) => Some(
                    self.plant
                        .residual_norm(&self.x.as_slice()[..n])
                        .map_err(|source| RunError::plant(&self.phase, t, source.into()))?,
                ),
                None => None,
            };
            if k.is_multiple_of(timing.control_every) {
                let (q, qdot) = self.x.as_slice().split_at(n);
                let mut estimate = match &mut self.estimator {
                    Some(e) => {
                        let noise = match self.frozen_noise {
                            Some(z) => z,
                            None => e
                                .noise_at(t)
                                .map_err(|source| RunError::estimator(&self.phase, t, source))?,
                        };
                        let (u, omega) = e
                            .measure(self.plant.model(), q, qdot, &noise)
                            .map_err(|source| RunError::estimator(&self.phase, t, source))?;
                        e.update(&u)
                            .map_err(|source| RunError::estimator(&self.phase, t, source))?;
                        let est = e
                            .estimate(&omega)
                            .map_err(|source| RunError::estimator(&self.phase, t, source))?;
                        let quality = e.quality(t);
                        self.quality = [
                            quality.c_w,
                            quality.d0_error_mm,
                            quality.d1_error_mm,
                            quality.mu0_angle_error_deg,
                        ];
                        self.q_hat = est.angles;
                        self.qdot_hat = est.rates;
                        Some(est)
                    }
                    None => None,
                };
                // What the controller receives: the measurement, unless a fault acts on it.
                let mut measured_at = t;
                let frozen = d
                    .sensor_faults
                    .iter()
                    .any(|f| f.kind == SensorFaultKind::Frozen && f.active(t));
                match (&self.held, frozen) {
                    (Some((at, held_estimate)), true) => {
                        measured_at = *at;
                        estimate = *held_estimate;
                    }
                    _ => {
                        self.sensed_q.copy_from_slice(q);
                        self.sensed_qdot.copy_from_slice(qdot);
                        self.held = Some((t, estimate));
                    }
                }
                for f in &d.sensor_faults {
                    if f.kind == SensorFaultKind::NonFinite && f.active(t) {
                        let coordinate = d.controller.controlled[f.coordinate];
                        self.sensed_q[coordinate] = f64::NAN;
                        if let (Some(est), Some(e)) = (&mut estimate, &d.estimator) {
                            for (j, &c) in e.coordinates.iter().enumerate() {
                                if c == coordinate {
                                    est.angles[j] = f64::NAN;
                                }
                            }
                        }
                    }
                }
                let sensed = Sensed {
                    t,
                    measured_at,
                    q: &self.sensed_q,
                    qdot: &self.sensed_qdot,
                    constraint_residual: residual,
                };
                let reference = Reference {
                    r: &self.r,
                    rdot: &self.rdot,
                    rddot: &self.rddot,
                };
                self.stage
                    .step(&sensed, estimate.as_ref(), &reference)
                    .map_err(|source| RunError::control(&self.phase, t, source))?;
                let out = self.stage.controller().output();
                self.u.copy_from_slice(self.stage.torque());
                self.u_b.copy_from_slice(out.u_b_motor.as_slice());
                if let Some(status) = self.stage.supervisor_status() {
                    let nu = self.u.len();
                    self.supervision[..nu].copy_from_slice(status.commanded());
                    for c in 0..nu {
                        self.supervision[nu + c] = intervention_mask(status, c);
                    }
                    self.supervision[2 * nu] = f64::from(u8::from(status.is_safe_state()));
                    self.supervision[2 * nu + 1] = fault_code(status.fault());
                }
                controls += 1;
                if every > 0 && controls.is_multiple_of(every) {
                    self.regressors.times.push(t);
                    self.regressors.values.extend_from_slice(out.jp.as_slice());
                }
                if let Some(obs) = observer.as_deref_mut() {
                    let c = self.stage.controller();
                    obs.control_instant(
                        k,
                        t,
                        self.stage.controlled_configuration(),
                        self.stage.controlled_rates(),
                        c.output(),
                        c.p_hat(),
                    );
                }
            }
            let row = &mut self.row;
            if self.estimator.is_some() {
                row[estimate_at..estimate_at + 3].copy_from_slice(&self.q_hat);
                row[estimate_at + 3..estimate_at + 6].copy_from_slice(&self.qdot_hat);
            }
            let mut put = |values: &[f64], at: &mut usize| {
                row[*at..*at + values.len()].copy_from_slice(values);
                *at += values.len();
            };
            put(&self.u, &mut at);
            put(&self.u_b, &mut at);
            if d.controller.supervisor.is_some() {
                put(&self.supervision, &mut at);
            }
            if let Some(residual) = residual {
                put(&[residual], &mut at);
            }
            if self.estimator.is_some() {
                put(&self.quality, &mut at);
            }
            self.recorder.push_row(&self.row)?;
            if k.is_multiple_of(4096) || k == total {
                progress(k, total);
            }
            if k == total {
                break;
            }
            for (i, m) in self.motor.iter_mut().enumerate() {
                *m = self.u[i] + self.w[i];
            }
            let plant = &mut self.plant;
            let motor = &self.motor;
            let user = &self.user;
            let phase = &self.phase;
            self.rk4.try_step(
                |ts, x, dx| {
                    plant
                        .derivative(x.as_slice(), motor, user, dx.as_mut_slice())
                        .map_err(|source: DynamicsError| RunError::plant(phase, ts, source.into()))
                },
                t,
                h,
                &mut self.x,
            )?;
        }
        Ok(())
    }

    /// The controller stage.
    pub fn stage(&self) -> &ControlStage {
        &self.stage
    }

    /// The record of the run (`failure`: why it ended early, if it did).
    pub fn into_output(self, failure: Option<&RunError>) -> RunOutput {
        let t_end = self
            .description
            .timing
            .time_of(self.description.timing.samples);
        RunOutput {
            failure: failure.map(|e| RunFailure::of(e, self.recorder.len())),
            quality_after_run: self.estimator.as_ref().map(|e| e.quality(t_end)),
            quality_after_warmup: self.warmup_quality,
            geometry_updates: self.stage.geometry_updates(),
            final_estimates: self.stage.controller().p_hat().as_slice().to_vec(),
            supervisor: self.stage.supervisor().map(SupervisorCounts::of),
            adaptation: {
                let c = self.stage.controller();
                (*c.adaptation().config() != iorac_control::AdaptationConfig::default())
                    .then(|| AdaptationCounts::of(c.adaptation(), c.plant().tree().blocks()))
            },
            name: self.name,
            recorder: self.recorder,
            regressors: self.regressors,
        }
    }
}

/// Runs feedback variant `variant` of `description` to the end (with its warm-up, taken
/// from `cache`).
pub fn run_variant(
    description: &RunDescription,
    variant: usize,
    cache: &WarmupCache,
    observer: Option<&mut dyn ControlObserver>,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<RunOutput, RunError> {
    let warmup = match &description.warmup {
        Some(_) => Some(cache.warm_up(description)?),
        None => None,
    };
    let mut sim = Simulation::new(description, variant, warmup.as_ref())?;
    sim.run(observer, progress)?;
    Ok(sim.into_output(None))
}

/// As [`run_variant`], but a run that fails part-way (e.g. a diverging loop) is returned with
/// the samples before the failure and [`RunOutput::failure`] set; only a run that cannot be
/// set up is an error.
pub fn attempt_variant(
    description: &RunDescription,
    variant: usize,
    cache: &WarmupCache,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<RunOutput, RunError> {
    let warmup = match &description.warmup {
        Some(_) => Some(cache.warm_up(description)?),
        None => None,
    };
    let mut sim = Simulation::new(description, variant, warmup.as_ref())?;
    let result = sim.run(None, progress);
    Ok(sim.into_output(result.as_ref().err()))
}

/// One unit of work of [`run_tasks`]: a variant of a scenario.
#[derive(Clone, Copy, Debug)]
pub struct Task<'a> {
    /// The scenario.
    pub description: &'a RunDescription,
    /// The variant.
    pub variant: usize,
}

/// The result of one task of [`run_tasks`] and its wall time.
#[derive(Debug)]
pub struct TaskResult {
    /// The run (with [`RunOutput::failure`] if it ended early), or why it could not be set up.
    pub output: Result<RunOutput, RunError>,
    /// Wall time of the task (s).
    pub seconds: f64,
}

/// Runs `tasks` on up to `jobs` threads (results in task order; bit-identical to sequential
/// runs). Longer tasks should come first for a balanced schedule. `progress(task, done,
/// total)` reports samples per task.
pub fn run_tasks(
    tasks: &[Task<'_>],
    jobs: usize,
    cache: &WarmupCache,
    progress: &(dyn Fn(usize, usize, usize) + Sync),
) -> Vec<TaskResult> {
    let slots: std::sync::Mutex<Vec<Option<TaskResult>>> =
        std::sync::Mutex::new((0..tasks.len()).map(|_| None).collect());
    run_tasks_with(tasks, jobs, cache, progress, &|i, result| {
        if let Ok(mut guard) = slots.lock() {
            guard[i] = Some(result);
        }
    });
    let results = match slots.into_inner() {
        Ok(r) => r,
        Err(p) => p.into_inner(),
    };
    results
        .into_iter()
        .map(|r| {
            r.unwrap_or_else(|| TaskResult {
                output: Err(RunError::Setup {
                    message: "a worker thread did not finish".into(),
                }),
                seconds: 0.0,
            })
        })
        .collect()
}

/// As [`run_tasks`], but each task's result goes to `done(task index, result)` on the worker
/// thread as soon as it is ready (e.g. to analyse and drop a scenario's runs while others
/// still run).
pub fn run_tasks_with(
    tasks: &[Task<'_>],
    jobs: usize,
    cache: &WarmupCache,
    progress: &(dyn Fn(usize, usize, usize) + Sync),
    done: &(dyn Fn(usize, TaskResult) + Sync),
) {
    let count = tasks.len();
    let jobs = jobs.clamp(1, count.max(1));
    let next = std::sync::atomic::AtomicUsize::new(0);
    std::thread::scope(|s| {
        for _ in 0..jobs {
            s.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                if i >= count {
                    break;
                }
                let task = tasks[i];
                let start = std::time::Instant::now();
                let mut report = |n: usize, total: usize| progress(i, n, total);
                let output = attempt_variant(task.description, task.variant, cache, &mut report);
                done(
                    i,
                    TaskResult {
                        output,
                        seconds: start.elapsed().as_secs_f64(),
                    },
                );
            });
        }
    });
}

/// Runs every feedback variant of `description` on up to `jobs` threads.
pub fn run_all(
    description: &RunDescription,
    jobs: usize,
    cache: &WarmupCache,
    progress: &(dyn Fn(usize, usize, usize) + Sync),
) -> Result<Vec<RunOutput>, RunError> {
    let tasks: Vec<Task> = (0..description.controller.variants.len())
        .map(|variant| Task {
            description,
            variant,
        })
        .collect();
    run_tasks(&tasks, jobs, cache, progress)
        .into_iter()
        .map(|r| {
            let out = r.output?;
            match &out.failure {
                Some(f) => Err(RunError::Setup {
                    message: match &f.hint {
                        Some(h) => format!("{} ({h})", f.message),
                        None => f.message.clone(),
                    },
                }),
                None => Ok(out),
            }
        })
        .collect()
}
