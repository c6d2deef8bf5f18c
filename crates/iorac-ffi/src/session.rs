//! The host-side objects behind both bindings (C here, Python in `iorac-py`): a loaded
//! scenario, the controller of one of its feedback variants, and the simulated plant
//! stepped by RK4. Construction allocates; [`ScenarioController::step`],
//! [`SteppedPlant::step`] and [`Scenario::reference`] do not.

use std::path::{Path, PathBuf};

use iorac_control::supervised::Reference;
use iorac_control::{ControlError, ControlOutput};
use iorac_dynamics::DynamicsError;
use iorac_sim::control_stage::{ControlStage, Sensed};
use iorac_sim::integrate::Rk4;
use iorac_sim::scenario::{self, RunDescription, ScenarioError};
use iorac_sim::sim_plant::SimulatedPlant;
use nalgebra::DVector;

/// Errors of the bindings' objects, with the library's messages.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    /// The scenario (or a model it names) could not be read or is invalid.
    #[error(transparent)]
    Scenario(Box<ScenarioError>),
    /// The controller could not be built or refused a step.
    #[error(transparent)]
    Control(#[from] ControlError),
    /// The simulated plant failed (e.g. a non-finite state).
    #[error(transparent)]
    Plant(#[from] DynamicsError),
    /// A simulator building block failed.
    #[error(transparent)]
    Sim(#[from] iorac_sim::error::SimError),
    /// An argument is wrong (a length, an index, a name).
    #[error("{0}")]
    Argument(String),
}

impl From<ScenarioError> for SessionError {
    fn from(e: ScenarioError) -> Self {
        Self::Scenario(Box::new(e))
    }
}

/// Result of the session objects.
pub type Result<T> = std::result::Result<T, SessionError>;

fn check_len(what: &str, got: usize, expected: usize) -> Result<()> {
    if got == expected {
        Ok(())
    } else {
        Err(SessionError::Argument(format!(
            "{what} has {got} entries, expected {expected}"
        )))
    }
}

/// Sizes of a scenario's vectors.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Dimensions {
    /// Coordinates of the model (`q`, `qdot` of the plant and of a controller step).
    pub coordinates: usize,
    /// Controlled coordinates (`r`, `rdot`, `rddot`; `eps`, `xi`, ...).
    pub controlled: usize,
    /// Motors (`u`, `u_b`).
    pub motors: usize,
    /// Uncertain parameters (`p_hat`).
    pub parameters: usize,
}

/// A compiled scenario file (see `iorac_sim::scenario`).
#[derive(Clone, Debug)]
pub struct Scenario {
    description: RunDescription,
}

impl Scenario {
    /// Reads, parses and compiles the scenario at `path`; `seed` replaces its seed;
    /// `controller_model`, if given, replaces its `models.controller` (a path relative to
    /// the working directory, or absolute).
    pub fn load(path: &Path, seed: Option<u64>, controller_model: Option<&Path>) -> Result<Self> {
        let Some(model) = controller_model else {
            return Ok(Self {
                description: scenario::load(path, seed)?,
            });
        };
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        let name = path.display().to_string();
        let mut file = scenario::parse(&text, &name)?;
        let model = std::path::absolute(model).map_err(|e| {
            SessionError::Argument(format!("controller model {}: {e}", model.display()))
        })?;
        file.models.controller = Some(model.display().to_string());
        Ok(Self {
            description: scenario::compile(file, path, &text, seed)?,
        })
    }

    /// Parses and compiles a scenario given as TOML text; model paths are relative to
    /// `base_dir`, and `name` names the text in error messages.
    pub fn from_toml(text: &str, base_dir: &Path, name: &str, seed: Option<u64>) -> Result<Self> {
        let path: PathBuf = base_dir.join(name);
        let file = scenario::parse(text, &path.display().to_string())?;
        Ok(Self {
            description: scenario::compile(file, &path, text, seed)?,
        })
    }

    /// The compiled description.
    pub fn description(&self) -> &RunDescription {
        &self.description
    }

    /// Sizes of its vectors.
    pub fn dimensions(&self) -> Dimensions {
        let d = &self.description;
        Dimensions {
            coordinates: d.plant.nq(),
            controlled: d.controller.n_controlled(),
            motors: d.plant.nu(),
            parameters: d.controller.np(),
        }
    }

    /// Names of the feedback variants (`[[feedback]]`, one closed-loop run each).
    pub fn variant_names(&self) -> Vec<String> {
        let v = &self.description.controller.variants;
        v.iter().map(|v| v.name.clone()).collect()
    }

    /// Index of the feedback variant called `name`.
    pub fn variant_index(&self, name: &str) -> Result<usize> {
        let names = self.variant_names();
        names.iter().position(|n| n == name).ok_or_else(|| {
            SessionError::Argument(format!(
                "no feedback variant '{name}' (the scenario has: {})",
                names.join(", ")
            ))
        })
    }

    /// The reference `r(t)`, `rdot(t)`, `rddot(t)` of the controlled coordinates into the
    /// given slices. Allocation-free.
    pub fn reference(
        &self,
        t: f64,
        r: &mut [f64],
        rdot: &mut [f64],
        rddot: &mut [f64],
    ) -> Result<()> {
        let m = self.description.controller.n_controlled();
        check_len("r", r.len(), m)?;
        check_len("rdot", rdot.len(), m)?;
        check_len("rddot", rddot.len(), m)?;
        self.description.signals.reference.eval(t, r, rdot, rddot)?;
        Ok(())
    }

    /// The disturbance torque `w(t)` added to each motor command (zeros without
    /// `[disturbance]`). Allocation-free.
    pub fn disturbance(&self, t: f64, w: &mut [f64]) -> Result<()> {
        check_len("w", w.len(), self.description.plant.nu())?;
        match &self.description.signals.disturbance {
            Some(s) => s.eval_value(t, w)?,
            None => w.fill(0.0),
        }
        Ok(())
    }
}

/// The controller of one feedback variant of a scenario (trees and closed chains): paper
/// Eqs. (14)-(16) on the controller's model, the adaptation at the scenario's control
/// period.
#[derive(Clone, Debug)]
pub struct ScenarioController {
    stage: ControlStage,
    dimensions: Dimensions,
    variant: String,
}

impl ScenarioController {
    /// The controller of feedback variant `variant` of `scenario`.
    pub fn new(scenario: &Scenario, variant: usize) -> Result<Self> {
        let names = scenario.variant_names();
        let Some(name) = names.get(variant) else {
            return Err(SessionError::Argument(format!(
                "feedback variant {variant} does not exist (the scenario has {}: {})",
                names.len(),
                names.join(", ")
            )));
        };
        if scenario.description.estimator.is_some() {
            return Err(SessionError::Argument(
                "scenarios with an [estimator] are not supported by the bindings' controller yet (run them with iorac.run / iorac run)".into(),
            ));
        }
        Ok(Self {
            stage: ControlStage::new(&scenario.description, variant, None)?,
            dimensions: scenario.dimensions(),
            variant: name.clone(),
        })
    }

    /// Sizes of its vectors.
    pub fn dimensions(&self) -> Dimensions {
        self.dimensions
    }
    /// Name of its feedback variant.
    pub fn variant(&self) -> &str {
        &self.variant
    }

    /// One control instant at time `t`: the measured state `(q, qdot)` of all coordinates
    /// (model order, taken at `t`) and the reference of the controlled coordinates. The
    /// torque uses the current estimate, which is then updated (explicit Euler over the
    /// control period). Returns the torque to apply, one per motor: the controller's `u`, or
    /// what the scenario's `[supervisor]` lets through (its limits, or its safe state after
    /// a fault). Allocation-free.
    pub fn step(
        &mut self,
        t: f64,
        q: &[f64],
        qdot: &[f64],
        r: &[f64],
        rdot: &[f64],
        rddot: &[f64],
    ) -> Result<&[f64]> {
        let d = self.dimensions;
        check_len("q", q.len(), d.coordinates)?;
        check_len("qdot", qdot.len(), d.coordinates)?;
        let sensed = Sensed {
            t,
            measured_at: t,
            q,
            qdot,
            constraint_residual: None,
        };
        self.stage
            .step(&sensed, None, &Reference { r, rdot, rddot })?;
        Ok(self.stage.torque())
    }

    /// The outputs of the last step (zeros before the first).
    pub fn output(&self) -> &ControlOutput {
        self.stage.controller().output()
    }
    /// The current parameter estimate (after the last update).
    pub fn p_hat(&self) -> &DVector<f64> {
        self.stage.controller().p_hat()
    }
    /// Parameter names (block order), e.g. `body2.m`.
    pub fn parameter_names(&self) -> Vec<String> {
        self.stage.parameter_names()
    }
    /// The control stage (the controller, the closed-chain part).
    pub fn stage(&self) -> &ControlStage {
        &self.stage
    }
}

/// The simulated true system of a scenario (paper Eq. 1 with the plant's true parameters,
/// a closed chain by constrained forward dynamics) with its state, stepped by classical RK4
/// with the motor torques held over the step.
#[derive(Clone, Debug)]
pub struct SteppedPlant {
    plant: SimulatedPlant,
    rk4: Rk4,
    x: DVector<f64>,
    t: f64,
    step: f64,
    motors: usize,
    user: Vec<f64>,
}

impl SteppedPlant {
    /// The plant of `scenario` at its initial state, time 0, step `1 / sim_rate_hz`.
    pub fn new(scenario: &Scenario) -> Self {
        let d = &scenario.description;
        let plant = SimulatedPlant::new(&d.plant, &d.controller.controlled);
        let n = plant.nq();
        Self {
            rk4: Rk4::new(2 * n),
            x: DVector::from_column_slice(&d.plant.initial_state),
            t: 0.0,
            step: d.timing.step,
            motors: d.plant.nu(),
            user: vec![0.0; d.plant.user_torques.len()],
            plant,
        }
    }

    /// Number of coordinates.
    pub fn nq(&self) -> usize {
        self.plant.nq()
    }
    /// Number of motors.
    pub fn nu(&self) -> usize {
        self.motors
    }
    /// The state `x = (q, qdot)`.
    pub fn state(&self) -> &[f64] {
        self.x.as_slice()
    }
    /// The time (s): 0 at creation, advanced by each step.
    pub fn time(&self) -> f64 {
        self.t
    }
    /// The scenario's plant step (s).
    pub fn default_step(&self) -> f64 {
        self.step
    }

    /// Sets the state and the time.
    pub fn set_state(&mut self, t: f64, q: &[f64], qdot: &[f64]) -> Result<()> {
        let n = self.nq();
        check_len("q", q.len(), n)?;
        check_len("qdot", qdot.len(), n)?;
        if let Some(bad) = q.iter().chain(qdot).chain([&t]).find(|x| !x.is_finite()) {
            return Err(SessionError::Argument(format!(
                "the plant state must be finite (found {bad})"
            )));
        }
        self.x.as_mut_slice()[..n].copy_from_slice(q);
        self.x.as_mut_slice()[n..].copy_from_slice(qdot);
        self.t = t;
        Ok(())
    }

    /// A consistent state with controlled coordinates `q_c` and rates `qdot_c` (a closed
    /// chain: the dependent coordinates solved by Newton; a tree: the coordinates
    /// themselves), as `(q, qdot)` of all coordinates.
    pub fn consistent_state(
        &mut self,
        q_c: &[f64],
        qdot_c: &[f64],
    ) -> Result<(Vec<f64>, Vec<f64>)> {
        Ok(self.plant.consistent_state(q_c, qdot_c)?)
    }

    /// `xdot = (qdot, qddot)` at the state `x` with the motor torques `motor` into `out`.
    /// Allocation-free.
    pub fn derivative(&mut self, x: &[f64], motor: &[f64], out: &mut [f64]) -> Result<()> {
        let n = self.nq();
        check_len("x", x.len(), 2 * n)?;
        check_len("xdot", out.len(), 2 * n)?;
        check_len("motor torques", motor.len(), self.motors)?;
        Ok(self.plant.derivative(x, motor, &self.user, out)?)
    }

    /// One RK4 step of `h` seconds with the motor torques `motor` held (command plus any
    /// disturbance). On an error the state is unchanged. Allocation-free.
    pub fn step(&mut self, motor: &[f64], h: f64) -> Result<()> {
        check_len("motor torques", motor.len(), self.motors)?;
        let plant = &mut self.plant;
        let user = &self.user;
        self.rk4.try_step(
            |_, x, dx| {
                plant
                    .derivative(x.as_slice(), motor, user, dx.as_mut_slice())
                    .map_err(SessionError::from)
            },
            self.t,
            h,
            &mut self.x,
        )?;
        self.t += h;
        Ok(())
    }
}
