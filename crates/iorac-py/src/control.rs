//! `iorac.Scenario`, `iorac.Controller`, `iorac.ControlOutput`, `iorac.Plant` and
//! `iorac.run`: scenario files, the controller of a feedback variant, the simulated plant and
//! whole closed-loop runs.

use std::path::PathBuf;

use iorac_control::ControlOutput;
use iorac_ffi::session::{Scenario, ScenarioController, SessionError, SteppedPlant};
use iorac_sim::runner::run_all;
use iorac_sim::warmup::WarmupCache;
use numpy::PyArrayDyn;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{matrix, vector, vector_out, ArrayArg};
use crate::error;
use crate::model::PyModel;
use numpy::PyArrayMethods;

fn session(e: SessionError) -> PyErr {
    match e {
        SessionError::Argument(m) => PyValueError::new_err(m),
        other => error::library(other),
    }
}

/// A compiled scenario file (``scenarios/*.toml``): models, timing, initial state,
/// uncertain-parameter blocks, gains, feedback variants, reference and disturbance.
#[pyclass(module = "iorac", name = "Scenario", frozen)]
pub struct PyScenario {
    pub(crate) inner: Scenario,
}

#[pymethods]
impl PyScenario {
    /// Reads, parses and compiles the scenario at ``path`` (model paths relative to it);
    /// ``seed`` replaces its seed; ``controller_model`` replaces ``models.controller``.
    #[new]
    #[pyo3(signature = (path, *, seed=None, controller_model=None))]
    fn new(path: PathBuf, seed: Option<u64>, controller_model: Option<PathBuf>) -> PyResult<Self> {
        let inner = Scenario::load(&path, seed, controller_model.as_deref()).map_err(session)?;
        Ok(Self { inner })
    }

    /// A scenario given as TOML text; model paths are relative to ``base_dir``.
    #[staticmethod]
    #[pyo3(signature = (text, *, base_dir=PathBuf::from("."), name="<scenario string>".to_string(), seed=None))]
    fn from_toml(text: &str, base_dir: PathBuf, name: String, seed: Option<u64>) -> PyResult<Self> {
        let inner = Scenario::from_toml(text, &base_dir, &name, seed).map_err(session)?;
        Ok(Self { inner })
    }

    /// A scenario given as the JSON text of its TOML tables (see :meth:`from_dict`).
    #[staticmethod]
    #[pyo3(signature = (text, *, base_dir=PathBuf::from("."), name="<scenario dict>".to_string(), seed=None))]
    fn from_json(text: &str, base_dir: PathBuf, name: String, seed: Option<u64>) -> PyResult<Self> {
        let value: toml::Value = serde_json::from_str(text)
            .map_err(|e| error::new_err(format!("{name}: not a scenario table: {e}")))?;
        let toml_text = toml::to_string(&value)
            .map_err(|e| error::new_err(format!("{name}: cannot be written as TOML: {e}")))?;
        Self::from_toml(&toml_text, base_dir, name, seed)
    }

    /// The scenario's ``name``.
    #[getter]
    fn name(&self) -> String {
        self.inner.description().name().to_string()
    }
    /// All coordinates of the plant model (the order of ``q``).
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.inner.description().plant.model.coordinate_names()
    }
    /// Controlled coordinates (the order of ``r``, ``eps``, ``xi``).
    #[getter]
    fn controlled_names(&self) -> Vec<String> {
        self.inner.description().controlled_names()
    }
    /// Motors (the order of ``u``).
    #[getter]
    fn motor_names(&self) -> Vec<String> {
        self.inner.description().plant.motor_names.clone()
    }
    /// Uncertain parameters (the order of ``p_hat``), ``<block>.<parameter>``.
    #[getter]
    fn parameter_names(&self) -> Vec<String> {
        self.inner.description().controller.parameter_names.clone()
    }
    /// Feedback variants (``[[feedback]]`` names), one closed-loop run each.
    #[getter]
    fn variant_names(&self) -> Vec<String> {
        self.inner.variant_names()
    }
    /// True parameter values of the blocks that give ``p_true`` (NaN elsewhere).
    #[getter]
    fn p_true<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        vector_out(py, &self.inner.description().controller.p_true)
    }
    /// Initial estimate.
    #[getter]
    fn p_hat0<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        vector_out(py, &self.inner.description().controller.p_hat0)
    }
    /// Timing: ``sim_rate_hz``, ``control_rate_hz``, ``duration_s``, ``sim_step_s``,
    /// ``control_period_s``, ``samples``, ``control_every``.
    #[getter]
    fn timing<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let t = self.inner.description().timing;
        let d = PyDict::new(py);
        d.set_item("sim_rate_hz", t.sim_rate_hz)?;
        d.set_item("control_rate_hz", t.control_rate_hz)?;
        d.set_item("duration_s", t.duration_s)?;
        d.set_item("sim_step_s", t.step)?;
        d.set_item("control_period_s", t.control_period())?;
        d.set_item("samples", t.samples)?;
        d.set_item("control_every", t.control_every)?;
        Ok(d)
    }
    /// The initial plant state ``(q, qdot)`` (all coordinates).
    #[getter]
    fn initial_state<'py>(
        &self,
        py: Python<'py>,
    ) -> (
        Bound<'py, numpy::PyArray1<f64>>,
        Bound<'py, numpy::PyArray1<f64>>,
    ) {
        let x = &self.inner.description().plant.initial_state;
        let n = x.len() / 2;
        (vector_out(py, &x[..n]), vector_out(py, &x[n..]))
    }
    /// The plant's model (true parameters), with its closures.
    #[getter]
    fn plant_model(&self) -> PyModel {
        let d = self.inner.description();
        PyModel::new(d.plant.model.clone(), d.plant.source.display().to_string())
    }
    /// The controller's model (the known part).
    #[getter]
    fn controller_model(&self) -> PyModel {
        let d = self.inner.description();
        PyModel::new(
            d.controller.model.clone(),
            d.controller.source.display().to_string(),
        )
    }

    /// The reference ``(r, rdot, rddot)`` of the controlled coordinates at ``t`` (s).
    #[allow(clippy::type_complexity)]
    fn reference<'py>(
        &self,
        py: Python<'py>,
        t: f64,
    ) -> PyResult<(
        Bound<'py, numpy::PyArray1<f64>>,
        Bound<'py, numpy::PyArray1<f64>>,
        Bound<'py, numpy::PyArray1<f64>>,
    )> {
        let m = self.inner.dimensions().controlled;
        let (mut r, mut rd, mut rdd) = (vec![0.0; m], vec![0.0; m], vec![0.0; m]);
        self.inner
            .reference(t, &mut r, &mut rd, &mut rdd)
            .map_err(session)?;
        Ok((
            vector_out(py, &r),
            vector_out(py, &rd),
            vector_out(py, &rdd),
        ))
    }

    /// The disturbance ``w(t)`` added to the motor command (zeros without one).
    fn disturbance<'py>(
        &self,
        py: Python<'py>,
        t: f64,
    ) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
        let mut w = vec![0.0; self.inner.dimensions().motors];
        self.inner.disturbance(t, &mut w).map_err(session)?;
        Ok(vector_out(py, &w))
    }

    /// The controller of a feedback variant (index or name; default the first).
    #[pyo3(signature = (variant=None))]
    fn controller(&self, variant: Option<&Bound<'_, PyAny>>) -> PyResult<PyController> {
        PyController::of(&self.inner, variant)
    }

    /// The simulated plant at the initial state.
    fn plant(&self) -> PyPlant {
        PyPlant {
            inner: SteppedPlant::new(&self.inner),
        }
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario('{}', variants={:?})",
            self.inner.description().path.display(),
            self.inner.variant_names()
        )
    }
}

/// Everything one control step computed (paper notation), as numpy arrays.
#[pyclass(module = "iorac", name = "ControlOutput", frozen)]
pub struct PyControlOutput {
    /// `u, u_b, u_b_motor, u_c, feedforward, eps, eps_dot, xi, zeta, zeta_dot, J_p
    /// (column-major), p_hat, torque`, one after the other (one allocation per step).
    values: Vec<f64>,
    motors: usize,
    controlled: usize,
    parameters: usize,
    t: f64,
}

/// The quantities of [`PyControlOutput`] in storage order.
#[derive(Clone, Copy)]
enum Field {
    U,
    UB,
    UBMotor,
    UC,
    Feedforward,
    Eps,
    EpsDot,
    Xi,
    Zeta,
    ZetaDot,
    Jp,
    PHat,
    Torque,
}

impl PyControlOutput {
    fn new(out: &ControlOutput, p_hat: &[f64], torque: &[f64], t: f64) -> Self {
        let (nu, m, np) = (out.u.len(), out.xi.len(), p_hat.len());
        let mut values = Vec::with_capacity(3 * nu + 8 * m + np * m + np);
        for v in [&out.u, &out.u_b, &out.u_b_motor, &out.u_c, &out.feedforward] {
            values.extend_from_slice(v.as_slice());
        }
        for v in [&out.eps, &out.eps_dot, &out.xi, &out.zeta, &out.zeta_dot] {
            values.extend_from_slice(v.as_slice());
        }
        values.extend_from_slice(out.jp.as_slice());
        values.extend_from_slice(p_hat);
        values.extend_from_slice(torque);
        Self {
            values,
            motors: nu,
            controlled: m,
            parameters: np,
            t,
        }
    }

    fn field(&self, f: Field) -> &[f64] {
        let (nu, m, np) = (self.motors, self.controlled, self.parameters);
        let sizes = [nu, m, nu, m, m, m, m, m, m, m, np * m, np, nu];
        let start: usize = sizes[..f as usize].iter().sum();
        &self.values[start..start + sizes[f as usize]]
    }

    fn array<'py>(&self, py: Python<'py>, f: Field) -> Bound<'py, numpy::PyArray1<f64>> {
        vector_out(py, self.field(f))
    }
}

#[pymethods]
impl PyControlOutput {
    /// Time of the step (s).
    #[getter]
    fn t(&self) -> f64 {
        self.t
    }
    /// Motor command ``u`` (Eq. 2), one per motor.
    #[getter]
    fn u<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        self.array(py, Field::U)
    }
    /// The torque to apply, one per motor: ``u``, or what the scenario's ``[supervisor]``
    /// lets through (its limits, or its safe state after a fault).
    #[getter]
    fn torque<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        self.array(py, Field::Torque)
    }
    /// Feedback term ``u_b`` (generalized, one per controlled coordinate).
    #[getter]
    fn u_b<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        self.array(py, Field::UB)
    }
    /// Feedback part of the motor command, ``J_u (J_u^T J_u)^-1 u_b``.
    #[getter]
    fn u_b_motor<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        self.array(py, Field::UBMotor)
    }
    /// Generalized control ``u_c = J_p^T p_hat + u_f + u_b`` (Eq. 14a).
    #[getter]
    fn u_c<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        self.array(py, Field::UC)
    }
    /// Feed-forward ``J_p^T p_hat + u_f`` (estimate before the update).
    #[getter]
    fn feedforward<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        self.array(py, Field::Feedforward)
    }
    /// Tracking error ``eps = q - r`` (Eq. 4).
    #[getter]
    fn eps<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        self.array(py, Field::Eps)
    }
    /// Its rate ``eps_dot = qdot - rdot``.
    #[getter]
    fn eps_dot<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        self.array(py, Field::EpsDot)
    }
    /// ``xi = eps_dot + K1 eps`` (Eq. 15a).
    #[getter]
    fn xi<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        self.array(py, Field::Xi)
    }
    /// ``zeta = rdot - K1 eps`` (Eq. 15a).
    #[getter]
    fn zeta<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        self.array(py, Field::Zeta)
    }
    /// ``zeta_dot = rddot - K1 eps_dot``.
    #[getter]
    fn zeta_dot<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        self.array(py, Field::ZetaDot)
    }
    /// Parameter Jacobian ``J_p`` (Eq. 16), ``(n_parameters, n_controlled)``.
    #[getter]
    fn jp<'py>(&self, py: Python<'py>) -> Bound<'py, PyArrayDyn<f64>> {
        let jp = nalgebra::DMatrix::from_column_slice(
            self.parameters,
            self.controlled,
            self.field(Field::Jp),
        );
        matrix(py, &jp)
    }
    /// The parameter estimate after this step's update (the next step's).
    #[getter]
    fn p_hat<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        self.array(py, Field::PHat)
    }
    fn __repr__(&self) -> String {
        format!(
            "ControlOutput(t={}, u={:?}, xi={:?})",
            self.t,
            self.field(Field::U),
            self.field(Field::Xi)
        )
    }
}

/// The controller of one feedback variant of a scenario (IO-RAC, PD or SMC with the
/// adaptation of Eq. 14b), for a tree or a closed chain.
#[pyclass(module = "iorac", name = "Controller")]
pub struct PyController {
    inner: ScenarioController,
    /// `q, qdot` (n each) then `r, rdot, rddot` (m each): the inputs of a step.
    inputs: Vec<f64>,
}

impl PyController {
    fn of(scenario: &Scenario, variant: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let index = match variant {
            None => 0,
            Some(v) => match v.extract::<String>() {
                Ok(name) => scenario.variant_index(&name).map_err(session)?,
                Err(_) => v.extract::<usize>().map_err(|_| {
                    PyValueError::new_err("variant must be a variant name (str) or an index (int)")
                })?,
            },
        };
        let inner = ScenarioController::new(scenario, index).map_err(session)?;
        let d = inner.dimensions();
        Ok(Self {
            inner,
            inputs: vec![0.0; 2 * d.coordinates + 3 * d.controlled],
        })
    }
}

#[pymethods]
impl PyController {
    /// The controller of a feedback variant (index or name; default the first) of a
    /// scenario (a :class:`Scenario` or the path of a scenario file).
    #[new]
    #[pyo3(signature = (scenario, variant=None))]
    fn new(scenario: &Bound<'_, PyAny>, variant: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        if let Ok(s) = scenario.cast::<PyScenario>() {
            return Self::of(&s.get().inner, variant);
        }
        let path: PathBuf = scenario
            .extract()
            .map_err(|_| PyValueError::new_err("scenario must be an iorac.Scenario or a path"))?;
        let s = Scenario::load(&path, None, None).map_err(session)?;
        Self::of(&s, variant)
    }

    /// One control instant at time ``t``: the measured state ``q``, ``qdot`` (all
    /// coordinates) and the reference ``r``, ``rdot``, ``rddot`` (controlled coordinates).
    /// The torque uses the current estimate, which is then updated over the control
    /// period. Returns a :class:`ControlOutput`.
    fn step(
        &mut self,
        t: f64,
        q: &Bound<'_, PyAny>,
        qdot: &Bound<'_, PyAny>,
        r: &Bound<'_, PyAny>,
        rdot: &Bound<'_, PyAny>,
        rddot: &Bound<'_, PyAny>,
    ) -> PyResult<PyControlOutput> {
        let d = self.inner.dimensions();
        let (n, m) = (d.coordinates, d.controlled);
        let (qs, rest) = self.inputs.split_at_mut(n);
        let (qdots, rest) = rest.split_at_mut(n);
        let (rs, rest) = rest.split_at_mut(m);
        let (rdots, rddots) = rest.split_at_mut(m);
        read_into("q", q, qs)?;
        read_into("qdot", qdot, qdots)?;
        read_into("r", r, rs)?;
        read_into("rdot", rdot, rdots)?;
        read_into("rddot", rddot, rddots)?;
        let torque = self
            .inner
            .step(t, qs, qdots, rs, rdots, rddots)
            .map_err(session)?
            .to_vec();
        Ok(PyControlOutput::new(
            self.inner.output(),
            self.inner.p_hat().as_slice(),
            &torque,
            t,
        ))
    }

    /// The current parameter estimate (after the last update).
    #[getter]
    fn p_hat<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        vector_out(py, self.inner.p_hat().as_slice())
    }
    /// Uncertain parameters (the order of ``p_hat``).
    #[getter]
    fn parameter_names(&self) -> Vec<String> {
        self.inner.parameter_names()
    }
    /// The feedback variant's name.
    #[getter]
    fn variant(&self) -> String {
        self.inner.variant().to_string()
    }
    /// Sizes: ``n_coordinates``, ``n_controlled``, ``n_motors``, ``n_parameters``.
    #[getter]
    fn dimensions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = self.inner.dimensions();
        let out = PyDict::new(py);
        out.set_item("n_coordinates", d.coordinates)?;
        out.set_item("n_controlled", d.controlled)?;
        out.set_item("n_motors", d.motors)?;
        out.set_item("n_parameters", d.parameters)?;
        Ok(out)
    }
}

/// Copies a vector argument of length `buf.len()` into `buf`: directly from a contiguous
/// float64 array, else through numpy's conversion (lists, other dtypes).
fn read_into(name: &str, a: &Bound<'_, PyAny>, buf: &mut [f64]) -> PyResult<()> {
    if let Ok(array) = a.cast::<numpy::PyArray1<f64>>() {
        // SAFETY: the slice is copied at once while the GIL is held; no Python code runs
        // meanwhile, so nothing can resize or write the array.
        if let Ok(s) = unsafe { array.as_slice() } {
            if s.len() == buf.len() {
                buf.copy_from_slice(s);
                return Ok(());
            }
        }
    }
    let converted: ArrayArg<'_> = a.extract()?;
    buf.copy_from_slice(&vector(name, &converted, buf.len())?);
    Ok(())
}

/// The simulated true system of a scenario (true parameters; closed chains by constrained
/// forward dynamics) with its state, stepped by classical RK4 with the motor torques held.
#[pyclass(module = "iorac", name = "Plant")]
pub struct PyPlant {
    inner: SteppedPlant,
}

#[pymethods]
impl PyPlant {
    /// The plant of a scenario (a :class:`Scenario` or a path) at its initial state.
    #[new]
    fn new(scenario: &Bound<'_, PyAny>) -> PyResult<Self> {
        if let Ok(s) = scenario.cast::<PyScenario>() {
            return Ok(Self {
                inner: SteppedPlant::new(&s.get().inner),
            });
        }
        let path: PathBuf = scenario
            .extract()
            .map_err(|_| PyValueError::new_err("scenario must be an iorac.Scenario or a path"))?;
        let s = Scenario::load(&path, None, None).map_err(session)?;
        Ok(Self {
            inner: SteppedPlant::new(&s),
        })
    }
    /// Time (s).
    #[getter]
    fn t(&self) -> f64 {
        self.inner.time()
    }
    /// Joint positions.
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        let n = self.inner.nq();
        vector_out(py, &self.inner.state()[..n])
    }
    /// Joint rates.
    #[getter]
    fn qdot<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        let n = self.inner.nq();
        vector_out(py, &self.inner.state()[n..])
    }
    /// The scenario's plant step (s).
    #[getter]
    fn step_s(&self) -> f64 {
        self.inner.default_step()
    }
    /// Sets the state (and the time).
    #[pyo3(signature = (q, qdot, t=0.0))]
    fn set_state(&mut self, q: ArrayArg<'_>, qdot: ArrayArg<'_>, t: f64) -> PyResult<()> {
        let n = self.inner.nq();
        let (q, qdot) = (vector("q", &q, n)?, vector("qdot", &qdot, n)?);
        self.inner.set_state(t, &q, &qdot).map_err(session)
    }
    /// One RK4 step of ``h`` seconds (default the scenario's plant step) with the motor
    /// torques held (command plus any disturbance).
    #[pyo3(signature = (motor, h=None))]
    fn step(&mut self, motor: ArrayArg<'_>, h: Option<f64>) -> PyResult<()> {
        let motor = vector("motor", &motor, self.inner.nu())?;
        let h = h.unwrap_or_else(|| self.inner.default_step());
        self.inner.step(&motor, h).map_err(session)
    }
    /// ``xdot = (qdot, qddot)`` at the state ``x = (q, qdot)`` with the motor torques.
    fn derivative<'py>(
        &mut self,
        py: Python<'py>,
        x: ArrayArg<'py>,
        motor: ArrayArg<'py>,
    ) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
        let n = self.inner.nq();
        let x = vector("x", &x, 2 * n)?;
        let motor = vector("motor", &motor, self.inner.nu())?;
        let mut out = vec![0.0; 2 * n];
        self.inner
            .derivative(&x, &motor, &mut out)
            .map_err(session)?;
        Ok(vector_out(py, &out))
    }
    /// A consistent state ``(q, qdot)`` with controlled coordinates ``q_c`` and rates
    /// ``qdot_c`` (closed chains: dependent coordinates by Newton).
    #[allow(clippy::type_complexity)]
    fn consistent_state<'py>(
        &mut self,
        py: Python<'py>,
        q_c: Vec<f64>,
        qdot_c: Vec<f64>,
    ) -> PyResult<(
        Bound<'py, numpy::PyArray1<f64>>,
        Bound<'py, numpy::PyArray1<f64>>,
    )> {
        let (q, qdot) = self
            .inner
            .consistent_state(&q_c, &qdot_c)
            .map_err(session)?;
        Ok((vector_out(py, &q), vector_out(py, &qdot)))
    }
}

/// Runs every feedback variant of a scenario (a :class:`Scenario` or a path) on up to
/// ``jobs`` threads, as ``iorac run`` does; returns a dict with ``columns`` (name to 1-D
/// array, named as the columns of ``timeseries.csv``: the shared ``t``, ``r.<c>``,
/// ``rdot.<c>``, ... then ``<run>.q.<joint>``, ``<run>.p_hat.<parameter>``,
/// ``<run>.u.<motor>``, ...), ``runs`` (variant names) and ``final_estimates``.
#[pyfunction]
#[pyo3(signature = (scenario, *, seed=None, jobs=1))]
pub fn run_scenario<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    seed: Option<u64>,
    jobs: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let loaded;
    let s: &Scenario = if let Ok(s) = scenario.cast::<PyScenario>() {
        if seed.is_some() {
            let path = s.get().inner.description().path.clone();
            loaded = Scenario::load(&path, seed, None).map_err(session)?;
            &loaded
        } else {
            &s.get().inner
        }
    } else {
        let path: PathBuf = scenario
            .extract()
            .map_err(|_| PyValueError::new_err("scenario must be an iorac.Scenario or a path"))?;
        loaded = Scenario::load(&path, seed, None).map_err(session)?;
        &loaded
    };
    let description = s.description();
    let runs = py
        .detach(|| {
            let cache = WarmupCache::new();
            run_all(description, jobs.max(1), &cache, &|_, _, _| {})
        })
        .map_err(error::library)?;
    let shared = iorac_sim::runner::RecordLayout::of(description).shared;
    let columns = PyDict::new(py);
    if let Some(first) = runs.first() {
        for (c, name) in first.recorder.column_names()[..shared].iter().enumerate() {
            let col = first.recorder.column_at(c).map_err(error::library)?;
            columns.set_item(name, vector_out(py, col.as_deref().unwrap_or(&[])))?;
        }
    }
    let finals = PyDict::new(py);
    for r in &runs {
        let names = r.recorder.column_names();
        for (c, name) in names.iter().enumerate().skip(shared) {
            let col = r.recorder.column_at(c).map_err(error::library)?;
            columns.set_item(
                format!("{}.{name}", r.name),
                vector_out(py, col.as_deref().unwrap_or(&[])),
            )?;
        }
        finals.set_item(&r.name, vector_out(py, &r.final_estimates))?;
    }
    let out = PyDict::new(py);
    out.set_item("columns", columns)?;
    out.set_item(
        "runs",
        runs.iter().map(|r| r.name.clone()).collect::<Vec<_>>(),
    )?;
    out.set_item("final_estimates", finals)?;
    out.set_item("scenario", description.name())?;
    Ok(out)
}
