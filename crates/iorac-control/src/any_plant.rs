//! One type for every plant view a controller can run on — an open tree ([`TreePlant`]), the
//! authors' form on a tree ([`ReferencePlant`]) or a closed chain on its independent
//! coordinates ([`ReducedPlant`]) — so that a runner can
//! hold a `Controller<AnyPlant>` for any model without being generic. Dispatch is one
//! `match` per call; nothing allocates.

use nalgebra::{DMatrix, DVector};

use crate::blocks::ParameterBlock;
use crate::error::Result;
use crate::plant::{CoriolisMode, PlantModel, TreePlant};
use crate::reduced::ReducedPlant;
use crate::reference_plant::ReferencePlant;
use iorac_dynamics::Model;

/// A tree or a reduced closed-chain plant view.
// One value per controller, built once and never moved in a loop: boxing the larger variant
// would only add an indirection to every control step.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug)]
pub enum AnyPlant {
    /// An open tree.
    Tree(TreePlant),
    /// The authors' controller form on an open tree (comparison only).
    Reference(ReferencePlant),
    /// A closed chain reduced to its independent coordinates.
    Reduced(ReducedPlant),
}

impl AnyPlant {
    /// The plant view of an open tree in `mode`: a [`TreePlant`] for an exact factorisation,
    /// a [`ReferencePlant`] for the authors' form (`input_jacobian`: n_u x n_q).
    pub fn tree_view(
        model: Model,
        blocks: Vec<ParameterBlock>,
        mode: CoriolisMode,
        input_jacobian: DMatrix<f64>,
    ) -> Result<Self> {
        Ok(match mode {
            CoriolisMode::Exact(_) => {
                Self::Tree(TreePlant::new(model, blocks, mode, input_jacobian)?)
            }
            CoriolisMode::Reference { fd_step } => {
                Self::Reference(ReferencePlant::new(model, blocks, fd_step, input_jacobian)?)
            }
        })
    }
    /// The full-coordinate tree view (the tree itself, the tree of the authors' form, or the
    /// full model of a reduced view).
    pub fn tree(&self) -> &TreePlant {
        match self {
            Self::Tree(p) => p,
            Self::Reference(p) => p.tree(),
            Self::Reduced(p) => p.full(),
        }
    }
    /// The full-coordinate tree view, mutably.
    pub fn tree_mut(&mut self) -> &mut TreePlant {
        match self {
            Self::Tree(p) => p,
            Self::Reference(p) => p.tree_mut(),
            Self::Reduced(p) => p.full_mut(),
        }
    }
    /// The Coriolis mode the view compensates with.
    pub fn mode(&self) -> CoriolisMode {
        match self {
            Self::Reference(p) => p.mode(),
            other => other.tree().mode(),
        }
    }
}

impl PlantModel for AnyPlant {
    fn nq(&self) -> usize {
        match self {
            Self::Tree(p) => p.nq(),
            Self::Reference(p) => p.nq(),
            Self::Reduced(p) => p.nq(),
        }
    }
    fn np(&self) -> usize {
        match self {
            Self::Tree(p) => p.np(),
            Self::Reference(p) => p.np(),
            Self::Reduced(p) => p.np(),
        }
    }
    fn nu(&self) -> usize {
        match self {
            Self::Tree(p) => p.nu(),
            Self::Reference(p) => p.nu(),
            Self::Reduced(p) => p.nu(),
        }
    }
    fn parameter_names(&self) -> Vec<String> {
        match self {
            Self::Tree(p) => p.parameter_names(),
            Self::Reference(p) => p.parameter_names(),
            Self::Reduced(p) => p.parameter_names(),
        }
    }
    fn evaluate(
        &mut self,
        t: f64,
        q: &[f64],
        qdot: &[f64],
        zeta: &[f64],
        zeta_dot: &[f64],
        p_hat: &[f64],
        feedforward: &mut DVector<f64>,
        jp: &mut DMatrix<f64>,
    ) -> Result<()> {
        match self {
            Self::Tree(p) => p.evaluate(t, q, qdot, zeta, zeta_dot, p_hat, feedforward, jp),
            Self::Reference(p) => p.evaluate(t, q, qdot, zeta, zeta_dot, p_hat, feedforward, jp),
            Self::Reduced(p) => p.evaluate(t, q, qdot, zeta, zeta_dot, p_hat, feedforward, jp),
        }
    }
    fn input_jacobian(&self) -> &DMatrix<f64> {
        match self {
            Self::Tree(p) => p.input_jacobian(),
            Self::Reference(p) => p.input_jacobian(),
            Self::Reduced(p) => p.input_jacobian(),
        }
    }
    fn input_jacobian_is_constant(&self) -> bool {
        match self {
            Self::Tree(p) => p.input_jacobian_is_constant(),
            Self::Reference(p) => p.input_jacobian_is_constant(),
            Self::Reduced(p) => p.input_jacobian_is_constant(),
        }
    }
    fn inertia_matrix_at(&mut self, q: &[f64], p: &[f64], out: &mut DMatrix<f64>) -> Result<()> {
        match self {
            Self::Tree(plant) => plant.inertia_matrix_at(q, p, out),
            Self::Reference(plant) => plant.inertia_matrix_at(q, p, out),
            Self::Reduced(plant) => plant.inertia_matrix_at(q, p, out),
        }
    }
}
