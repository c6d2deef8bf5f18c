//! The types of the multibody kernels' C interface: a model loaded from a URDF file, its
//! workspace (where the kernels of `iorac-dynamics` compute, wrapped by the C functions of
//! the crate root), and the codes of the results [`crate::iorac_dynamics_result`] reads in
//! place and of the Coriolis factorisations.

use iorac_dynamics::{model_from_urdf_file, Data, DynamicsError, Factorisation, Model};

/// Which result of the workspace [`crate::iorac_dynamics_result`] reads (numbers are
/// stable; new results are appended).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum IoracDynamicsResult {
    /// `M(q)` of [`crate::iorac_inertia_matrix`]: `nq x nq`, column-major.
    InertiaMatrix = 0,
    /// `C(q, qdot)` of [`crate::iorac_coriolis_matrix`]: `nq x nq`, column-major.
    CoriolisMatrix = 1,
    /// `tau = M a + C(q, qdot) v + g` of [`crate::iorac_inverse_dynamics`]: `nq`.
    Torque = 2,
    /// `g(q)` of [`crate::iorac_generalized_gravity`]: `nq`.
    Gravity = 3,
    /// `Y` of [`crate::iorac_regressor`] (paper Eq. 16, `Y pi = tau`): `nq x 10 n_bodies`,
    /// column-major, ten columns a body (m, m c, rotational inertia about the body origin).
    Regressor = 4,
    /// The inertial part `Y_I` of the regressor (`Y = Y_I + Y_g`): as [`Self::Regressor`].
    RegressorInertial = 5,
    /// The gravity part `Y_g` of the regressor: as [`Self::Regressor`].
    RegressorGravity = 6,
    /// `qddot` of [`crate::iorac_forward_dynamics`]: `nq`.
    Qddot = 7,
}

impl IoracDynamicsResult {
    pub(crate) fn from_code(code: u32) -> Option<Self> {
        use IoracDynamicsResult::*;
        [
            InertiaMatrix,
            CoriolisMatrix,
            Torque,
            Gravity,
            Regressor,
            RegressorInertial,
            RegressorGravity,
            Qddot,
        ]
        .into_iter()
        .find(|r| *r as u32 == code)
    }
}

/// The factorisation of the Coriolis matrix (a number of the C interface).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum IoracFactorisation {
    /// The Christoffel-consistent `C` (`Mdot - 2 C` skew-symmetric; paper Eq. 1).
    Christoffel = 0,
    /// The body-Jacobian form `C = sum J^T (H Jdot + omega x H J)`.
    BodyJacobian = 1,
}

pub(crate) fn factorisation_from_code(code: u32) -> Option<Factorisation> {
    match code {
        c if c == IoracFactorisation::Christoffel as u32 => Some(Factorisation::Christoffel),
        c if c == IoracFactorisation::BodyJacobian as u32 => Some(Factorisation::BodyJacobian),
        _ => None,
    }
}

/// Sizes of a model.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct IoracModelDimensions {
    /// Coordinates (moving joints): the length of `q`, `qdot`, `v`, `a`, `tau`.
    pub n_coordinates: usize,
    /// Bodies (links on fixed joints merged into the body they are fixed to).
    pub n_bodies: usize,
    /// Regressor columns, ten a body.
    pub n_parameters: usize,
}

/// A multibody model (opaque), immutable once loaded.
pub struct IoracModel {
    pub(crate) inner: Model,
}

/// The workspace of one model's kernels, holding their last results (opaque).
pub struct IoracDynamicsData {
    pub(crate) inner: Data,
}

impl IoracModel {
    pub(crate) fn load(path: &str) -> Result<Self, DynamicsError> {
        model_from_urdf_file(path.as_ref()).map(|inner| Self { inner })
    }

    pub(crate) fn dimensions(&self) -> IoracModelDimensions {
        let nbodies = self.inner.nbodies();
        IoracModelDimensions {
            n_coordinates: self.inner.nq(),
            n_bodies: nbodies,
            n_parameters: iorac_dynamics::PARAMETERS_PER_BODY * nbodies,
        }
    }
}

impl IoracDynamicsData {
    pub(crate) fn new(model: &IoracModel) -> Self {
        Self {
            inner: Data::new(&model.inner),
        }
    }

    /// The coordinates of the model the workspace was made for.
    pub(crate) fn nq(&self) -> usize {
        self.inner.tau().len()
    }

    /// The values of `which` with its rows and columns (a vector has one column).
    pub(crate) fn result(&self, which: IoracDynamicsResult) -> (&[f64], usize, usize) {
        fn matrix(m: &nalgebra::DMatrix<f64>) -> (&[f64], usize, usize) {
            (m.as_slice(), m.nrows(), m.ncols())
        }
        use IoracDynamicsResult::*;
        let d = &self.inner;
        match which {
            InertiaMatrix => matrix(d.inertia_matrix()),
            CoriolisMatrix => matrix(d.coriolis_matrix()),
            Regressor => matrix(d.regressor()),
            RegressorInertial => matrix(d.regressor_inertial()),
            RegressorGravity => matrix(d.regressor_gravity()),
            Torque => (d.tau().as_slice(), d.tau().len(), 1),
            Gravity => (d.gravity().as_slice(), d.gravity().len(), 1),
            Qddot => (d.qddot().as_slice(), d.qddot().len(), 1),
        }
    }
}
