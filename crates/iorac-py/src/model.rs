//! `iorac.Model`: a multibody model (URDF or TOML description, trees and closed chains) and
//! its dynamics, numpy in and out, one state or a batch.

use std::path::PathBuf;

use iorac_dynamics::model_file::{constrained_model_from_toml_str, load_constrained_model_file};
use iorac_dynamics::reduction::{reduced_dynamics, tangent_basis, ReducedData, Reduction};
use iorac_dynamics::{
    coriolis_matrix, forward_dynamics, frame_jacobian, frame_pose, generalized_gravity,
    inertia_matrix, inverse_dynamics, load_urdf_file, load_urdf_str, regressor, Data,
    Factorisation, Model, UrdfOptions,
};
use numpy::PyArrayDyn;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{
    batch, matrix, same_rows, slotine_li_states, vector, vector_out, ArrayArg, Stack,
};
use crate::error;

/// Parses a factorisation name.
pub fn factorisation(name: &str) -> PyResult<Factorisation> {
    match name {
        "christoffel" => Ok(Factorisation::Christoffel),
        "body_jacobian" | "body-jacobian" => Ok(Factorisation::BodyJacobian),
        _ => Err(PyValueError::new_err(format!(
            "unknown factorisation '{name}' (allowed: 'christoffel', 'body_jacobian')"
        ))),
    }
}

/// A closed chain's reduction and its workspace.
#[derive(Clone, Debug)]
struct ClosedChain {
    reduction: Reduction,
    rd: ReducedData,
}

/// A multibody model (paper Eq. 1): a tree of revolute, prismatic and fixed joints from a
/// URDF or a TOML model description, with frames, damping, joint limits and, for a closed
/// chain, its loop closures and independent coordinates (Eq. 23).
///
/// Every dynamics method takes one state (vectors of length ``nq``) or a batch (arrays of
/// shape ``(N, nq)``) and returns arrays with a leading batch axis for a batch.
#[pyclass(module = "iorac", name = "Model")]
#[derive(Clone)]
pub struct PyModel {
    pub(crate) model: Model,
    data: Data,
    closed: Option<ClosedChain>,
    warnings: Vec<String>,
    source: String,
}

impl PyModel {
    pub(crate) fn new(model: Model, source: String) -> Self {
        Self {
            data: Data::new(&model),
            model,
            closed: None,
            warnings: Vec::new(),
            source,
        }
    }

    fn with_constraints(
        constrained: iorac_dynamics::model_file::ConstrainedModel,
        source: String,
    ) -> PyResult<Self> {
        let closed = if constrained.constraints.rows() == 0 {
            None
        } else {
            let reduction = constrained.reduction().map_err(error::dynamics)?;
            let rd = ReducedData::new(&constrained.model, &reduction);
            Some(ClosedChain { reduction, rd })
        };
        let mut m = Self::new(constrained.model, source);
        m.closed = closed;
        Ok(m)
    }

    fn frame(&self, frame: &Bound<'_, PyAny>) -> PyResult<usize> {
        if let Ok(name) = frame.extract::<String>() {
            return self.model.frame_index(&name).map_err(error::dynamics);
        }
        let index: usize = frame.extract().map_err(|_| {
            PyValueError::new_err("frame must be a frame name (str) or an index (int)")
        })?;
        if index >= self.model.frames().len() {
            return Err(PyValueError::new_err(format!(
                "frame index {index} out of range (the model has {} frames)",
                self.model.frames().len()
            )));
        }
        Ok(index)
    }

    fn closed_chain(&mut self) -> PyResult<&mut ClosedChain> {
        self.closed.as_mut().ok_or_else(|| {
            error::new_err(format!(
                "{}: the model has no closures ([[closures]] / [[joint_constraints]] with [reduction]); it is a tree",
                self.source
            ))
        })
    }
}

fn urdf_options(
    merge_fixed_links: bool,
    keep_links: Vec<String>,
    allow_nonphysical_inertia: bool,
) -> UrdfOptions {
    UrdfOptions {
        merge_fixed_links,
        keep_links,
        allow_nonphysical_inertia,
    }
}

#[pymethods]
impl PyModel {
    /// Loads a URDF file (revolute, continuous, prismatic and fixed joints; links on fixed
    /// joints merged into their bodies unless ``merge_fixed_links=False`` or named in
    /// ``keep_links``). Non-physical inertias are errors unless
    /// ``allow_nonphysical_inertia=True`` (then listed in ``warnings``).
    #[staticmethod]
    #[pyo3(signature = (path, *, merge_fixed_links=true, keep_links=Vec::new(), allow_nonphysical_inertia=false))]
    fn from_urdf(
        path: PathBuf,
        merge_fixed_links: bool,
        keep_links: Vec<String>,
        allow_nonphysical_inertia: bool,
    ) -> PyResult<Self> {
        let options = urdf_options(merge_fixed_links, keep_links, allow_nonphysical_inertia);
        let imported = load_urdf_file(&path, &options).map_err(error::dynamics)?;
        let mut m = Self::new(imported.model, path.display().to_string());
        m.warnings = imported.warnings;
        Ok(m)
    }

    /// Parses URDF text (``source`` names it in error messages); options as
    /// :meth:`from_urdf`.
    #[staticmethod]
    #[pyo3(signature = (xml, *, source="<urdf string>".to_string(), merge_fixed_links=true, keep_links=Vec::new(), allow_nonphysical_inertia=false))]
    fn from_urdf_string(
        xml: &str,
        source: String,
        merge_fixed_links: bool,
        keep_links: Vec<String>,
        allow_nonphysical_inertia: bool,
    ) -> PyResult<Self> {
        let options = urdf_options(merge_fixed_links, keep_links, allow_nonphysical_inertia);
        let imported = load_urdf_str(xml, &source, &options).map_err(error::dynamics)?;
        let mut m = Self::new(imported.model, source);
        m.warnings = imported.warnings;
        Ok(m)
    }

    /// Loads a TOML model description (``models/*.toml``: bodies, frames, point weights,
    /// damping, a URDF to start from, closures and ``[reduction]``).
    #[staticmethod]
    fn from_toml(path: PathBuf) -> PyResult<Self> {
        let constrained = load_constrained_model_file(&path).map_err(error::dynamics)?;
        Self::with_constraints(constrained, path.display().to_string())
    }

    /// Parses a TOML model description given as text; a ``urdf = ...`` path in it is
    /// relative to ``base_dir``.
    #[staticmethod]
    #[pyo3(signature = (text, *, base_dir=PathBuf::from("."), source="<toml string>".to_string()))]
    fn from_toml_string(text: &str, base_dir: PathBuf, source: String) -> PyResult<Self> {
        let constrained =
            constrained_model_from_toml_str(text, &source, &base_dir).map_err(error::dynamics)?;
        Self::with_constraints(constrained, source)
    }

    /// Loads a ``.urdf`` (default options) or a TOML model description, by extension.
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        if path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("urdf"))
        {
            Self::from_urdf(path, true, Vec::new(), false)
        } else {
            Self::from_toml(path)
        }
    }

    /// Number of coordinates (moving joints).
    #[getter]
    fn nq(&self) -> usize {
        self.model.nq()
    }
    /// Moving joints: the order of ``q`` and of every row and column.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.model.coordinate_names()
    }
    /// Bodies (one per moving joint, in model order).
    #[getter]
    fn body_names(&self) -> Vec<String> {
        self.model.bodies().iter().map(|b| b.name.clone()).collect()
    }
    /// Frames (links, merged links, model-file frames), for :meth:`frame_pose`.
    #[getter]
    fn frame_names(&self) -> Vec<String> {
        self.model.frames().iter().map(|f| f.name.clone()).collect()
    }
    /// Regressor columns, ten per body: ``<link>.m, .mx, .my, .mz, .Ixx, .Ixy, .Iyy, .Ixz,
    /// .Iyz, .Izz``.
    #[getter]
    fn parameter_names(&self) -> Vec<String> {
        self.model.parameter_names()
    }
    /// The model's values of the regressor parameters (``Y @ parameters = tau``).
    #[getter]
    fn parameters<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        vector_out(py, &self.model.parameters())
    }
    /// Viscous damping per joint (not included in ``tau``).
    #[getter]
    fn damping<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        vector_out(py, self.model.damping())
    }
    /// Gravity in the root frame (m/s^2).
    #[getter]
    fn gravity<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        let g = self.model.gravity();
        vector_out(py, &[g.x, g.y, g.z])
    }
    /// Joint limits, shape ``(nq, 4)``: lower, upper, velocity, effort (inf: no limit).
    #[getter]
    fn joint_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArrayDyn<f64>> {
        let l = self.model.joint_limits();
        let m = nalgebra::DMatrix::from_fn(l.len(), 4, |i, j| match j {
            0 => l[i].lower,
            1 => l[i].upper,
            2 => l[i].velocity,
            _ => l[i].effort,
        });
        matrix(py, &m)
    }
    /// Links on fixed joints merged into bodies: ``(link, joint, body or None)``.
    #[getter]
    fn merged_links(&self) -> Vec<(String, String, Option<String>)> {
        let bodies = self.model.bodies();
        self.model
            .merged_links()
            .iter()
            .map(|l| {
                (
                    l.name.clone(),
                    l.joint_name.clone(),
                    l.body.map(|b| bodies[b].name.clone()),
                )
            })
            .collect()
    }
    /// Warnings of the import (non-physical inertias loaded anyway).
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.warnings.clone()
    }
    /// Whether the model has loop closures (then :meth:`reduced_dynamics` applies).
    #[getter]
    fn is_closed_chain(&self) -> bool {
        self.closed.is_some()
    }
    /// Independent coordinates of a closed chain (``[reduction] independent``), else ``[]``.
    #[getter]
    fn independent_joints(&self) -> Vec<String> {
        let names = self.model.coordinate_names();
        self.closed
            .as_ref()
            .map(|c| {
                c.reduction
                    .independent()
                    .iter()
                    .map(|&i| names[i].clone())
                    .collect()
            })
            .unwrap_or_default()
    }

    fn __repr__(&self) -> String {
        format!(
            "Model('{}', nq={}, joints={:?}{})",
            self.source,
            self.model.nq(),
            self.model.coordinate_names(),
            if self.closed.is_some() {
                ", closed chain"
            } else {
                ""
            }
        )
    }

    /// Inertia matrix ``M(q)`` (CRBA): ``(nq, nq)``, or ``(N, nq, nq)`` for a batch.
    fn inertia_matrix<'py>(
        &mut self,
        py: Python<'py>,
        q: ArrayArg<'py>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let n = self.model.nq();
        let q = batch("q", &q, n)?;
        let mut out = Stack::new(&q, &[n, n]);
        for k in 0..q.rows {
            let m =
                inertia_matrix(&self.model, &mut self.data, q.row(k)).map_err(error::dynamics)?;
            out.push_matrix(m);
        }
        out.into_py(py)
    }

    /// Coriolis matrix ``C(q, qdot)``: the Christoffel-consistent factorisation, or
    /// ``factorisation="body_jacobian"``. ``(nq, nq)`` or ``(N, nq, nq)``.
    #[pyo3(signature = (q, qdot, factorisation="christoffel"))]
    fn coriolis_matrix<'py>(
        &mut self,
        py: Python<'py>,
        q: ArrayArg<'py>,
        qdot: ArrayArg<'py>,
        factorisation: &str,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let f = self::factorisation(factorisation)?;
        let n = self.model.nq();
        let (q, qdot) = (batch("q", &q, n)?, batch("qdot", &qdot, n)?);
        same_rows(&q, &[("qdot", &qdot)])?;
        let mut out = Stack::new(&q, &[n, n]);
        for k in 0..q.rows {
            let c = coriolis_matrix(&self.model, &mut self.data, q.row(k), qdot.row(k), f)
                .map_err(error::dynamics)?;
            out.push_matrix(c);
        }
        out.into_py(py)
    }

    /// Generalized gravity ``g(q)``: ``(nq,)`` or ``(N, nq)``.
    fn generalized_gravity<'py>(
        &mut self,
        py: Python<'py>,
        q: ArrayArg<'py>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let n = self.model.nq();
        let q = batch("q", &q, n)?;
        let mut out = Stack::new(&q, &[n]);
        for k in 0..q.rows {
            let g = generalized_gravity(&self.model, &mut self.data, q.row(k))
                .map_err(error::dynamics)?;
            out.push(g.as_slice());
        }
        out.into_py(py)
    }

    /// Inverse dynamics ``tau = M(q) qddot + C(q, qdot) qdot + g(q)`` (damping not
    /// included): ``(nq,)`` or ``(N, nq)``.
    fn inverse_dynamics<'py>(
        &mut self,
        py: Python<'py>,
        q: ArrayArg<'py>,
        qdot: ArrayArg<'py>,
        qddot: ArrayArg<'py>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let n = self.model.nq();
        let q = batch("q", &q, n)?;
        let qdot = batch("qdot", &qdot, n)?;
        let qddot = batch("qddot", &qddot, n)?;
        same_rows(&q, &[("qdot", &qdot), ("qddot", &qddot)])?;
        let mut out = Stack::new(&q, &[n]);
        for k in 0..q.rows {
            let (qk, vk) = (q.row(k), qdot.row(k));
            let tau = inverse_dynamics(
                &self.model,
                &mut self.data,
                qk,
                vk,
                vk,
                qddot.row(k),
                Factorisation::Christoffel,
            )
            .map_err(error::dynamics)?;
            out.push(tau.as_slice());
        }
        out.into_py(py)
    }

    /// Slotine-Li torque ``tau = M(q) a + C(q, qdot) v + g(q)`` (``v`` defaults to
    /// ``qdot``, ``a`` to zeros): ``(nq,)`` or ``(N, nq)``.
    #[pyo3(signature = (q, qdot, v=None, a=None, factorisation="christoffel"))]
    fn slotine_li_torque<'py>(
        &mut self,
        py: Python<'py>,
        q: ArrayArg<'py>,
        qdot: ArrayArg<'py>,
        v: Option<ArrayArg<'py>>,
        a: Option<ArrayArg<'py>>,
        factorisation: &str,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let f = self::factorisation(factorisation)?;
        let n = self.model.nq();
        let [q, qdot, v, a] = slotine_li_states(n, &q, &qdot, v.as_ref(), a.as_ref())?;
        let mut out = Stack::new(&q, &[n]);
        for k in 0..q.rows {
            let tau = inverse_dynamics(
                &self.model,
                &mut self.data,
                q.row(k),
                qdot.row(k),
                v.row(k),
                a.row(k),
                f,
            )
            .map_err(error::dynamics)?;
            out.push(tau.as_slice());
        }
        out.into_py(py)
    }

    /// Regressor ``Y(q, qdot, v, a)`` with ``Y @ parameters`` equal to the Slotine-Li
    /// torque (Eq. 16): ``(nq, 10 nbodies)`` or ``(N, nq, 10 nbodies)``.
    #[pyo3(signature = (q, qdot, v=None, a=None, factorisation="christoffel"))]
    fn regressor<'py>(
        &mut self,
        py: Python<'py>,
        q: ArrayArg<'py>,
        qdot: ArrayArg<'py>,
        v: Option<ArrayArg<'py>>,
        a: Option<ArrayArg<'py>>,
        factorisation: &str,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let f = self::factorisation(factorisation)?;
        let n = self.model.nq();
        let [q, qdot, v, a] = slotine_li_states(n, &q, &qdot, v.as_ref(), a.as_ref())?;
        let np = self.model.parameter_names().len();
        let mut out = Stack::new(&q, &[n, np]);
        for k in 0..q.rows {
            let y = regressor(
                &self.model,
                &mut self.data,
                q.row(k),
                qdot.row(k),
                v.row(k),
                a.row(k),
                f,
            )
            .map_err(error::dynamics)?;
            out.push_matrix(y);
        }
        out.into_py(py)
    }

    /// All terms at once, as a dict of arrays (batched like the inputs): ``M``, ``C``,
    /// ``C_qdot``, ``gravity``, ``tau`` (Slotine-Li, ``v`` defaults to ``qdot``, ``a`` to
    /// zeros) and ``regressor`` — the fields of ``iorac dynamics``.
    #[pyo3(signature = (q, qdot, v=None, a=None, factorisation="christoffel"))]
    fn dynamics<'py>(
        &mut self,
        py: Python<'py>,
        q: ArrayArg<'py>,
        qdot: ArrayArg<'py>,
        v: Option<ArrayArg<'py>>,
        a: Option<ArrayArg<'py>>,
        factorisation: &str,
    ) -> PyResult<Bound<'py, PyDict>> {
        let f = self::factorisation(factorisation)?;
        let n = self.model.nq();
        let [q, qdot, v, a] = slotine_li_states(n, &q, &qdot, v.as_ref(), a.as_ref())?;
        let np = self.model.parameter_names().len();
        let mut m_out = Stack::new(&q, &[n, n]);
        let mut c_out = Stack::new(&q, &[n, n]);
        let mut cq_out = Stack::new(&q, &[n]);
        let mut g_out = Stack::new(&q, &[n]);
        let mut tau_out = Stack::new(&q, &[n]);
        let mut y_out = Stack::new(&q, &[n, np]);
        let mut cq = vec![0.0; n];
        let (model, data) = (&self.model, &mut self.data);
        for k in 0..q.rows {
            let (qk, qdk) = (q.row(k), qdot.row(k));
            m_out.push_matrix(inertia_matrix(model, data, qk).map_err(error::dynamics)?);
            let c = coriolis_matrix(model, data, qk, qdk, f).map_err(error::dynamics)?;
            c_out.push_matrix(c);
            for (i, x) in cq.iter_mut().enumerate() {
                *x = (0..n).map(|j| c[(i, j)] * qdk[j]).sum();
            }
            cq_out.push(&cq);
            g_out.push(
                generalized_gravity(model, data, qk)
                    .map_err(error::dynamics)?
                    .as_slice(),
            );
            // tau as `inverse_dynamics` gives it (gravity as the base's acceleration where
            // the model allows: the shared recursion of the regressor rounds differently)
            let (vk, ak) = (v.row(k), a.row(k));
            let tau = inverse_dynamics(model, data, qk, qdk, vk, ak, f).map_err(error::dynamics)?;
            tau_out.push(tau.as_slice());
            y_out.push_matrix(regressor(model, data, qk, qdk, vk, ak, f).map_err(error::dynamics)?);
        }
        let d = PyDict::new(py);
        d.set_item("M", m_out.into_py(py)?)?;
        d.set_item("C", c_out.into_py(py)?)?;
        d.set_item("C_qdot", cq_out.into_py(py)?)?;
        d.set_item("gravity", g_out.into_py(py)?)?;
        d.set_item("tau", tau_out.into_py(py)?)?;
        d.set_item("regressor", y_out.into_py(py)?)?;
        Ok(d)
    }

    /// Forward dynamics ``qddot = M^-1 (tau - C qdot - g - D qdot)``: ``(nq,)`` or
    /// ``(N, nq)``.
    fn forward_dynamics<'py>(
        &mut self,
        py: Python<'py>,
        q: ArrayArg<'py>,
        qdot: ArrayArg<'py>,
        tau: ArrayArg<'py>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let n = self.model.nq();
        let q = batch("q", &q, n)?;
        let qdot = batch("qdot", &qdot, n)?;
        let tau = batch("tau", &tau, n)?;
        same_rows(&q, &[("qdot", &qdot), ("tau", &tau)])?;
        let mut out = Stack::new(&q, &[n]);
        for k in 0..q.rows {
            let qdd = forward_dynamics(
                &self.model,
                &mut self.data,
                q.row(k),
                qdot.row(k),
                tau.row(k),
            )
            .map_err(error::dynamics)?;
            out.push(qdd.as_slice());
        }
        out.into_py(py)
    }

    /// World pose of a frame (name or index) at ``q``: a 4 x 4 homogeneous transform
    /// (``(N, 4, 4)`` for a batch).
    fn frame_pose<'py>(
        &mut self,
        py: Python<'py>,
        q: ArrayArg<'py>,
        frame: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let f = self.frame(frame)?;
        let n = self.model.nq();
        let q = batch("q", &q, n)?;
        let mut out = Stack::new(&q, &[4, 4]);
        for k in 0..q.rows {
            iorac_dynamics::forward_kinematics(&self.model, &mut self.data, q.row(k))
                .map_err(error::dynamics)?;
            let p = frame_pose(&self.model, &self.data, f).map_err(error::dynamics)?;
            let mut h = nalgebra::DMatrix::identity(4, 4);
            for i in 0..3 {
                for j in 0..3 {
                    h[(i, j)] = p.rotation[(i, j)];
                }
                h[(i, 3)] = p.translation[i];
            }
            out.push_matrix(&h);
        }
        out.into_py(py)
    }

    /// Frame Jacobian (name or index) at ``q``: ``(6, nq)``, rows linear velocity of the
    /// frame origin then angular velocity, world axes (``(N, 6, nq)`` for a batch).
    fn frame_jacobian<'py>(
        &mut self,
        py: Python<'py>,
        q: ArrayArg<'py>,
        frame: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let f = self.frame(frame)?;
        let n = self.model.nq();
        let q = batch("q", &q, n)?;
        let mut out = Stack::new(&q, &[6, n]);
        for k in 0..q.rows {
            let j = frame_jacobian(&self.model, &mut self.data, q.row(k), f)
                .map_err(error::dynamics)?;
            out.push_matrix(j);
        }
        out.into_py(py)
    }

    /// Closed chains: the tangent basis ``T(q)`` (``qdot = T qdot_r``, Eq. 23),
    /// ``(nq, n_r)``.
    fn tangent_basis<'py>(
        &mut self,
        py: Python<'py>,
        q: ArrayArg<'py>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let n = self.model.nq();
        let q = vector("q", &q, n)?;
        let model = self.model.clone();
        let c = self.closed_chain()?;
        let t = tangent_basis(&model, &c.reduction, &mut c.rd, &q).map_err(error::dynamics)?;
        Ok(matrix(py, t))
    }

    /// Closed chains: the reduced model of Eq. 23 at a consistent state, as a dict:
    /// ``constraint_residual``, ``constraint_jacobian``, ``T``, ``Tdot``,
    /// ``M_r = T^T M T``, ``C_r = T^T C T + T^T M Tdot``, ``C_r_qdot_r``,
    /// ``h_r = T^T (g + D qdot)`` and ``reduced_joint_torque_map = T^T``.
    #[pyo3(signature = (q, qdot, factorisation="christoffel"))]
    fn reduced_dynamics<'py>(
        &mut self,
        py: Python<'py>,
        q: ArrayArg<'py>,
        qdot: ArrayArg<'py>,
        factorisation: &str,
    ) -> PyResult<Bound<'py, PyDict>> {
        let f = self::factorisation(factorisation)?;
        let n = self.model.nq();
        let q = vector("q", &q, n)?;
        let qdot = vector("qdot", &qdot, n)?;
        let model = self.model.clone();
        let c = self.closed_chain()?;
        let residual: Vec<f64> = {
            let (data, cdata) = c.rd.parts_mut();
            c.reduction
                .constraints()
                .residual(&model, data, cdata, &q)
                .map_err(error::dynamics)?
                .iter()
                .copied()
                .collect()
        };
        let rd = reduced_dynamics(&model, &c.reduction, &mut c.rd, &q, &qdot, f)
            .map_err(error::dynamics)?;
        let d = PyDict::new(py);
        d.set_item("constraint_residual", vector_out(py, &residual))?;
        d.set_item(
            "constraint_jacobian",
            matrix(py, rd.constraint_data().jacobian()),
        )?;
        d.set_item("T", matrix(py, rd.tangent_basis()))?;
        d.set_item("Tdot", matrix(py, rd.tangent_basis_derivative()))?;
        d.set_item("M_r", matrix(py, rd.mass()))?;
        d.set_item("C_r", matrix(py, rd.coriolis()))?;
        d.set_item("C_r_qdot_r", vector_out(py, rd.coriolis_qdot().as_slice()))?;
        d.set_item("h_r", vector_out(py, rd.h().as_slice()))?;
        d.set_item(
            "reduced_joint_torque_map",
            matrix(py, &rd.tangent_basis().transpose()),
        )?;
        Ok(d)
    }
}
