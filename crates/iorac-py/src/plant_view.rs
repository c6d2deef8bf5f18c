//! `iorac.PlantView`: the plant view of paper Eqs. (15b)-(16) on a tree, the feed-forward
//! `J_p^T p_hat + u_f` and the parameter Jacobian `J_p` of the uncertain parameters.

use std::path::PathBuf;

use iorac_control::{controller_from_entries, AnyPlant, CoriolisMode, PlantModel};
use iorac_dynamics::model_file::{load_model_file_with_warnings, parse_model_file};
use nalgebra::{DMatrix, DVector};
use numpy::PyArrayDyn;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{matrix, vector, vector_out, ArrayArg};
use crate::control::PyScenario;
use crate::error;
use crate::model::factorisation;

/// The plant view of a tree (paper Eqs. 15b-16): the controller's model (the known part)
/// and its uncertain-parameter blocks, with ``J_p^T p + u_f = M zeta_dot + C zeta + h``.
#[pyclass(module = "iorac", name = "PlantView")]
pub struct PyPlantView {
    plant: AnyPlant,
    feedforward: DVector<f64>,
    jp: DMatrix<f64>,
}

impl PyPlantView {
    fn new(plant: AnyPlant) -> Self {
        let (nq, np) = (plant.nq(), plant.np());
        Self {
            plant,
            feedforward: DVector::zeros(nq),
            jp: DMatrix::zeros(np, nq),
        }
    }
}

#[pymethods]
impl PyPlantView {
    /// The plant view of a TOML model description with ``[[uncertain]]`` groups (as
    /// ``iorac dynamics --model``): each uncertain body's known part is its entry's
    /// ``nominal``; one motor per joint.
    #[staticmethod]
    #[pyo3(signature = (path, factorisation="christoffel"))]
    fn from_model_file(path: PathBuf, factorisation: &str) -> PyResult<Self> {
        let f = self::factorisation(factorisation)?;
        let source = path.display().to_string();
        let (model, _) = load_model_file_with_warnings(&path).map_err(error::dynamics)?;
        let text = std::fs::read_to_string(&path)
            .map_err(|e| error::new_err(format!("{source}: cannot read the file: {e}")))?;
        let file = parse_model_file(&text, &source).map_err(error::dynamics)?;
        if file.uncertain.is_empty() {
            return Err(error::new_err(format!(
                "{source}: the model declares no [[uncertain]] parameters"
            )));
        }
        let (controller, blocks) = controller_from_entries(&model, &file.uncertain, true, &source)
            .map_err(|e| error::new_err(format!("{source}: {e}")))?;
        let nq = controller.nq();
        let plant = AnyPlant::tree_view(
            controller,
            blocks,
            CoriolisMode::Exact(f),
            DMatrix::identity(nq, nq),
        )
        .map_err(|e| error::new_err(format!("{source}: {e}")))?;
        Ok(Self::new(plant))
    }

    /// The controller's plant view of a scenario on a tree (its controller model, blocks,
    /// factorisation and input Jacobian).
    #[staticmethod]
    fn from_scenario(scenario: &PyScenario) -> PyResult<Self> {
        let d = scenario.inner.description();
        if d.controller.closure.is_some() {
            return Err(error::new_err(
                "the scenario's controller works on a closed chain: use Controller.step (its plant view depends on the reduction at each state)",
            ));
        }
        let mode = match d.controller.coriolis {
            iorac_sim::scenario::description::CoriolisForm::Exact(f) => CoriolisMode::Exact(f),
            iorac_sim::scenario::description::CoriolisForm::Reference { fd_step } => {
                CoriolisMode::Reference { fd_step }
            }
        };
        let plant = AnyPlant::tree_view(
            d.controller.model.clone(),
            d.controller.blocks.clone(),
            mode,
            d.plant.motor_jacobian.clone(),
        )
        .map_err(error::library)?;
        Ok(Self::new(plant))
    }

    /// Number of coordinates.
    #[getter]
    fn nq(&self) -> usize {
        self.plant.nq()
    }
    /// Number of uncertain parameters.
    #[getter]
    fn np(&self) -> usize {
        self.plant.np()
    }
    /// Uncertain parameters (the rows of ``J_p``), ``<block>.<parameter>``.
    #[getter]
    fn parameter_names(&self) -> Vec<String> {
        self.plant.parameter_names()
    }

    /// At the state ``(q, qdot)`` with ``zeta``, ``zeta_dot`` (Eq. 15a) and the estimate
    /// ``p_hat`` (default zeros): a dict with ``feedforward = J_p^T p_hat + u_f`` and
    /// ``J_p`` (``(np, nq)``); with ``p_hat`` zero the feed-forward is the known part
    /// ``u_f = M0 zeta_dot + C0 zeta + h0``.
    #[pyo3(signature = (q, qdot, zeta, zeta_dot, p_hat=None, t=0.0))]
    #[allow(clippy::too_many_arguments)]
    fn evaluate<'py>(
        &mut self,
        py: Python<'py>,
        q: ArrayArg<'py>,
        qdot: ArrayArg<'py>,
        zeta: ArrayArg<'py>,
        zeta_dot: ArrayArg<'py>,
        p_hat: Option<ArrayArg<'py>>,
        t: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (n, np) = (self.plant.nq(), self.plant.np());
        let q = vector("q", &q, n)?;
        let qdot = vector("qdot", &qdot, n)?;
        let zeta = vector("zeta", &zeta, n)?;
        let zeta_dot = vector("zeta_dot", &zeta_dot, n)?;
        let p_hat = match p_hat {
            Some(p) => vector("p_hat", &p, np)?,
            None => vec![0.0; np],
        };
        self.plant
            .evaluate(
                t,
                &q,
                &qdot,
                &zeta,
                &zeta_dot,
                &p_hat,
                &mut self.feedforward,
                &mut self.jp,
            )
            .map_err(error::library)?;
        let d = PyDict::new(py);
        d.set_item("feedforward", vector_out(py, self.feedforward.as_slice()))?;
        let jp: Bound<'py, PyArrayDyn<f64>> = matrix(py, &self.jp);
        d.set_item("J_p", jp)?;
        Ok(d)
    }
}
