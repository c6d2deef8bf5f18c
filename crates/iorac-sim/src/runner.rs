//! The multi-rate closed loop of spec arm4d.md §7.1 (experiments §0): RK4 plant at the sim
//! rate with the input held over each step, controller at the control rate on the 1-based
//! samples n = k, 2k, ... (k = sim rate / control rate; n = 2, 4, ... for 500/250 Hz, i.e.
//! t = (n - 1) h = 0.002, 0.006, ...), its torque held (zero-order hold) until the next
//! control instant and zero before the first one, and the disturbance sample f_w(t_n) added
//! at every sim step.
//!
//! Per sample n = 1 ... N (t_n = (n - 1) h):
//! 1. if n is a control instant: controller step at (t_n, q, qdot, r, rdot, rddot) with the
//!    current estimates; the torque u and feedback u_b are held; p_hat is updated;
//! 2. record row n: `t, r, rdot, [w], q, qdot, p_hat, u, u_b`, where q, qdot are the state
//!    at t_n (before step n), p_hat the estimate **used** at t_n (before its update), u and
//!    u_b the held values applied during step n, w the disturbance sample of step n;
//! 3. if n < N: x(t_{n+1}) = RK4 step of `M qddot = J_u^T (u + w) - C qdot - g - D qdot`
//!    (the plant model, true parameters) with the input constant over the step.
//!
//! [`Simulation::new`] allocates everything; [`Simulation::run`] allocates nothing
//! (recorder and snapshot buffers are preallocated for the whole run).

use iorac_control::{ControlError, ControlOutput, Controller, TreePlant};
use iorac_dynamics::{forward_dynamics, Data, DynamicsError};
use nalgebra::{DMatrix, DVector};

use crate::error::SimError;
use crate::integrate::Rk4;
use crate::recorder::Recorder;
use crate::scenario::{Scenario, ScenarioError};

/// Errors of a closed-loop run.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The controller failed (e.g. a non-finite state).
    #[error("controller '{run}' at t = {t} s: {source}")]
    Control {
        /// Run (feedback variant) name.
        run: String,
        /// Time of the failure (s).
        t: f64,
        /// The control crate's error.
        #[source]
        source: Box<ControlError>,
    },
    /// The plant's forward dynamics failed (e.g. a non-finite state after divergence).
    #[error("plant of run '{run}' at t = {t} s: {source}")]
    Plant {
        /// Run name.
        run: String,
        /// Time of the failure (s).
        t: f64,
        /// The dynamics crate's error.
        #[source]
        source: Box<DynamicsError>,
    },
    /// A simulator building block failed.
    #[error(transparent)]
    Sim(Box<SimError>),
    /// The scenario is invalid.
    #[error(transparent)]
    Scenario(Box<ScenarioError>),
    /// An output could not be written or an analysis could not be computed.
    #[error("{what}: {message}")]
    Output {
        /// The file or the analysis.
        what: String,
        /// What went wrong.
        message: String,
    },
}

impl From<SimError> for RunError {
    fn from(e: SimError) -> Self {
        RunError::Sim(Box::new(e))
    }
}

impl From<ScenarioError> for RunError {
    fn from(e: ScenarioError) -> Self {
        RunError::Scenario(Box::new(e))
    }
}

/// Something that watches the controller at every control instant (tests, monitors).
pub trait ControlObserver {
    /// Called after the controller step at the 1-based sample `n` (time `t`), with the
    /// measured state, the step's outputs (computed with the estimates before the update)
    /// and the updated estimate `p_hat_next`. Must not allocate if the run is to stay
    /// allocation-free.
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
    /// Columns of each matrix (joints).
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
    /// maps the parameters to joint torques, `J_p^T p`.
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
#[derive(Clone, Debug)]
pub struct RunOutput {
    /// Run (feedback variant) name.
    pub name: String,
    /// Every sample: see [`column_names`].
    pub recorder: Recorder,
    /// `J_p` snapshots (every `output.regressor_every_s`).
    pub regressors: RegressorSnapshots,
}

/// Column names of a run's recorder for `nq` joints, the parameter names, and whether a
/// disturbance is recorded: `t, r1.., rdot1.., [w1..], q1.., qdot1.., p_hat.<name>..,
/// u1.., u_b1..` (joint indices 1-based).
pub fn column_names(nq: usize, parameter_names: &[String], disturbance: bool) -> Vec<String> {
    let mut names = vec!["t".to_string()];
    let joints = |prefix: &str, names: &mut Vec<String>| {
        for j in 1..=nq {
            names.push(format!("{prefix}{j}"));
        }
    };
    joints("r", &mut names);
    joints("rdot", &mut names);
    if disturbance {
        joints("w", &mut names);
    }
    joints("q", &mut names);
    joints("qdot", &mut names);
    for p in parameter_names {
        names.push(format!("p_hat.{p}"));
    }
    joints("u", &mut names);
    joints("u_b", &mut names);
    names
}

/// One closed-loop run, preallocated.
pub struct Simulation<'a> {
    scenario: &'a Scenario,
    name: String,
    controller: Controller<TreePlant>,
    plant_data: Data,
    rk4: Rk4,
    x: DVector<f64>,
    tau: Vec<f64>,
    u: Vec<f64>,
    u_b: Vec<f64>,
    w: Vec<f64>,
    r: Vec<f64>,
    rdot: Vec<f64>,
    rddot: Vec<f64>,
    row: Vec<f64>,
    recorder: Recorder,
    regressors: RegressorSnapshots,
    snapshot_every: usize,
    identity_input: bool,
}

impl<'a> Simulation<'a> {
    /// Prepares the run of feedback variant `index` of `scenario` (allocates the recorder
    /// for all samples).
    pub fn new(scenario: &'a Scenario, index: usize) -> Result<Self, RunError> {
        let nq = scenario.nq();
        let np = scenario.np();
        let name = scenario.variants[index.min(scenario.variants.len() - 1)]
            .name
            .clone();
        let controller = scenario
            .controller(index)
            .map_err(|source| RunError::Control {
                run: name.clone(),
                t: 0.0,
                source: Box::new(source),
            })?;
        let names = column_names(
            nq,
            &scenario.parameter_names,
            scenario.disturbance.is_some(),
        );
        let recorder = Recorder::new(names.iter().cloned(), scenario.samples)?;
        let mut x = DVector::zeros(2 * nq);
        x.as_mut_slice()[..nq].copy_from_slice(&scenario.file.initial.q);
        x.as_mut_slice()[nq..].copy_from_slice(&scenario.file.initial.qdot);
        let period = scenario.control_every as f64 * scenario.step;
        let every_s = scenario.file.output.regressor_every_s;
        let snapshot_every = if every_s > 0.0 {
            ((every_s / period).round() as usize).max(1)
        } else {
            0
        };
        let controls = scenario.samples / scenario.control_every;
        let snapshots = controls.checked_div(snapshot_every).map_or(0, |k| k + 1);
        let identity_input = scenario.input_jacobian == DMatrix::identity(nq, nq);
        Ok(Self {
            scenario,
            name,
            controller,
            plant_data: Data::new(&scenario.plant),
            rk4: Rk4::new(2 * nq),
            x,
            tau: vec![0.0; nq],
            u: vec![0.0; nq],
            u_b: vec![0.0; nq],
            w: vec![0.0; nq],
            r: vec![0.0; nq],
            rdot: vec![0.0; nq],
            rddot: vec![0.0; nq],
            row: vec![0.0; names.len()],
            recorder,
            regressors: RegressorSnapshots {
                times: Vec::with_capacity(snapshots),
                values: Vec::with_capacity(snapshots * np * nq),
                np,
                nq,
            },
            snapshot_every,
            identity_input,
        })
    }

    /// Runs all samples. `progress(done, total)` is called every 4096 samples and at the
    /// end; `observer` (if any) at every control instant. Allocates nothing.
    pub fn run(
        &mut self,
        mut observer: Option<&mut dyn ControlObserver>,
        progress: &mut dyn FnMut(usize, usize),
    ) -> Result<(), RunError> {
        let sc = self.scenario;
        let nq = sc.nq();
        let h = sc.step;
        let period = sc.control_every as f64 * h;
        let total = sc.samples;
        let mut controls = 0usize;
        for n in 1..=total {
            let t = sc.time_of(n);
            sc.reference
                .eval(t, &mut self.r, &mut self.rdot, &mut self.rddot)?;
            if let Some(d) = &sc.disturbance {
                d.eval_value(t, &mut self.w)?;
            }
            let p_used_offset = {
                // Row: t, r, rdot, [w], q, qdot, p_hat (before the update), then u, u_b.
                let row = &mut self.row;
                let mut k = 0;
                row[k] = t;
                k += 1;
                row[k..k + nq].copy_from_slice(&self.r);
                k += nq;
                row[k..k + nq].copy_from_slice(&self.rdot);
                k += nq;
                if sc.disturbance.is_some() {
                    row[k..k + nq].copy_from_slice(&self.w);
                    k += nq;
                }
                row[k..k + 2 * nq].copy_from_slice(self.x.as_slice());
                k += 2 * nq;
                let p = self.controller.p_hat();
                row[k..k + p.len()].copy_from_slice(p.as_slice());
                k + p.len()
            };
            if n.is_multiple_of(sc.control_every) {
                let (q, qdot) = self.x.as_slice().split_at(nq);
                let out = self
                    .controller
                    .step(t, q, qdot, &self.r, &self.rdot, &self.rddot, period)
                    .map_err(|source| RunError::Control {
                        run: self.name.clone(),
                        t,
                        source: Box::new(source),
                    })?;
                self.u.copy_from_slice(out.u.as_slice());
                self.u_b.copy_from_slice(out.u_b_motor.as_slice());
                controls += 1;
                if self.snapshot_every > 0 && controls.is_multiple_of(self.snapshot_every) {
                    self.regressors.times.push(t);
                    self.regressors.values.extend_from_slice(out.jp.as_slice());
                }
                if let Some(obs) = observer.as_deref_mut() {
                    let out = self.controller.output();
                    obs.control_instant(n, t, q, qdot, out, self.controller.p_hat());
                }
            }
            let k = p_used_offset;
            self.row[k..k + nq].copy_from_slice(&self.u);
            self.row[k + nq..k + 2 * nq].copy_from_slice(&self.u_b);
            self.recorder.push_row(&self.row)?;
            if n.is_multiple_of(4096) || n == total {
                progress(n, total);
            }
            if n == total {
                break;
            }
            // Plant input J_u^T (u + w), held over the step.
            for j in 0..nq {
                self.tau[j] = self.u[j] + self.w[j];
            }
            if !self.identity_input {
                let ju = &sc.input_jacobian;
                for j in 0..nq {
                    let mut s = 0.0;
                    for i in 0..ju.nrows() {
                        s += ju[(i, j)] * (self.u[i] + self.w[i]);
                    }
                    self.tau[j] = s;
                }
            }
            let plant = &sc.plant;
            let data = &mut self.plant_data;
            let tau = &self.tau;
            let name = &self.name;
            self.rk4.try_step(
                |ts, x, dx| {
                    let (q, qdot) = x.as_slice().split_at(nq);
                    let qddot = forward_dynamics(plant, data, q, qdot, tau).map_err(|source| {
                        RunError::Plant {
                            run: name.clone(),
                            t: ts,
                            source: Box::new(source),
                        }
                    })?;
                    dx.as_mut_slice()[..nq].copy_from_slice(qdot);
                    dx.as_mut_slice()[nq..].copy_from_slice(qddot.as_slice());
                    Ok::<(), RunError>(())
                },
                t,
                h,
                &mut self.x,
            )?;
        }
        Ok(())
    }

    /// The controller (estimates, gains).
    pub fn controller(&self) -> &Controller<TreePlant> {
        &self.controller
    }

    /// The record of the run so far.
    pub fn into_output(self) -> RunOutput {
        RunOutput {
            name: self.name,
            recorder: self.recorder,
            regressors: self.regressors,
        }
    }
}

/// Runs feedback variant `index` of `scenario` to the end.
pub fn run_variant(
    scenario: &Scenario,
    index: usize,
    observer: Option<&mut dyn ControlObserver>,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<RunOutput, RunError> {
    let mut sim = Simulation::new(scenario, index)?;
    sim.run(observer, progress)?;
    Ok(sim.into_output())
}

/// Runs every feedback variant of `scenario`, at most `jobs` at a time on threads (results
/// in variant order; bit-identical to sequential runs). `progress(done, total)` counts
/// samples over all variants.
pub fn run_all(
    scenario: &Scenario,
    jobs: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Vec<RunOutput>, RunError> {
    let count = scenario.variants.len();
    let total = count * scenario.samples;
    let done = std::sync::atomic::AtomicUsize::new(0);
    let jobs = jobs.clamp(1, count.max(1));
    let mut results: Vec<Option<Result<RunOutput, RunError>>> = (0..count).map(|_| None).collect();
    let next = std::sync::atomic::AtomicUsize::new(0);
    let slots = std::sync::Mutex::new(&mut results);
    std::thread::scope(|s| {
        for _ in 0..jobs {
            s.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                if i >= count {
                    break;
                }
                let mut last = 0usize;
                let mut report = |n: usize, _total: usize| {
                    let d =
                        done.fetch_add(n - last, std::sync::atomic::Ordering::SeqCst) + n - last;
                    last = n;
                    progress(d, total);
                };
                let r = run_variant(scenario, i, None, &mut report);
                if let Ok(mut guard) = slots.lock() {
                    guard[i] = Some(r);
                }
            });
        }
    });
    results
        .into_iter()
        .enumerate()
        .map(|(i, r)| {
            r.unwrap_or_else(|| {
                Err(RunError::Output {
                    what: format!("run '{}'", scenario.variants[i].name),
                    message: "the worker thread did not finish".into(),
                })
            })
        })
        .collect()
}
