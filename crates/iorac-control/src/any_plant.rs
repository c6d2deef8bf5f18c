//! One type for every plant view a controller can run on — an open tree ([`TreePlant`]) or
//! a closed chain on its independent coordinates ([`ReducedPlant`]) — so that a runner can
//! hold a `Controller<AnyPlant>` for any model without being generic. Dispatch is one
//! `match` per call; nothing allocates.

use nalgebra::{DMatrix, DVector};

use crate::error::Result;
use crate::plant::{PlantModel, TreePlant};
use crate::reduced::ReducedPlant;

/// A tree or a reduced closed-chain plant view.
// One value per controller, built once and never moved in a loop: boxing the larger variant
// would only add an indirection to every control step.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug)]
pub enum AnyPlant {
    /// An open tree.
    Tree(TreePlant),
    /// A closed chain reduced to its independent coordinates.
    Reduced(ReducedPlant),
}

impl AnyPlant {
    /// The full-coordinate tree view (the tree itself, or the full model of a reduced view).
    pub fn tree(&self) -> &TreePlant {
        match self {
            Self::Tree(p) => p,
            Self::Reduced(p) => p.full(),
        }
    }
    /// The full-coordinate tree view, mutably.
    pub fn tree_mut(&mut self) -> &mut TreePlant {
        match self {
            Self::Tree(p) => p,
            Self::Reduced(p) => p.full_mut(),
        }
    }
}

impl PlantModel for AnyPlant {
    fn nq(&self) -> usize {
        match self {
            Self::Tree(p) => p.nq(),
            Self::Reduced(p) => p.nq(),
        }
    }
    fn np(&self) -> usize {
        match self {
            Self::Tree(p) => p.np(),
            Self::Reduced(p) => p.np(),
        }
    }
    fn nu(&self) -> usize {
        match self {
            Self::Tree(p) => p.nu(),
            Self::Reduced(p) => p.nu(),
        }
    }
    fn parameter_names(&self) -> Vec<String> {
        match self {
            Self::Tree(p) => p.parameter_names(),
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
            Self::Reduced(p) => p.evaluate(t, q, qdot, zeta, zeta_dot, p_hat, feedforward, jp),
        }
    }
    fn input_jacobian(&self) -> &DMatrix<f64> {
        match self {
            Self::Tree(p) => p.input_jacobian(),
            Self::Reduced(p) => p.input_jacobian(),
        }
    }
    fn input_jacobian_is_constant(&self) -> bool {
        match self {
            Self::Tree(p) => p.input_jacobian_is_constant(),
            Self::Reduced(p) => p.input_jacobian_is_constant(),
        }
    }
    fn inertia_matrix_at(&mut self, q: &[f64], p: &[f64], out: &mut DMatrix<f64>) -> Result<()> {
        match self {
            Self::Tree(plant) => plant.inertia_matrix_at(q, p, out),
            Self::Reduced(plant) => plant.inertia_matrix_at(q, p, out),
        }
    }
}
