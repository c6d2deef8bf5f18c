//! Eq. (3), (15b): uncertain-parameter blocks. Each block owns some entries of `p` and
//! contributes the matching rows of the parameter Jacobian `J_p` (n_p x n_q), such that
//! `J_p^T p + u_f = M zeta_dot + C zeta + h` (Eq. 16).

use iorac_dynamics::{Model, SpatialInertia, PARAMETER_SUFFIXES};
use nalgebra::{Matrix3, Vector3};

use crate::error::{ControlError, Result};

/// An uncertain-parameter block of a tree model.
#[derive(Clone, Debug, PartialEq)]
pub enum ParameterBlock {
    /// The ten standard inertial parameters of a body (mass, first moment, inertia about the
    /// body frame origin in body axes); rows are the body's regressor columns (inertial and,
    /// if the body's weight is enabled, gravity part).
    RigidBody {
        /// Block name (prefix of the parameter names).
        name: String,
        /// Body index.
        body: usize,
    },
    /// The paper's body (Eqs. 20-21): mass at the body frame origin and diagonal moments in
    /// body axes (inertia only), weight through four gravity-only point masses at the
    /// vertices of a load tetrahedron, the 4th being `m - (c1 + c2 + c3)`.
    /// Parameters `[m, phi_xx, phi_yy, phi_zz, c1, c2, c3]`.
    PaperBody {
        /// Block name.
        name: String,
        /// Body index (its own inertia in the model is the known part, usually zero).
        body: usize,
        /// Frame indices of the four tetrahedron vertices.
        vertices: [usize; 4],
    },
    /// The TAWE form of the paper's body (docs/models/tawe.md#hand-block, Eqs. 20-21 with a full
    /// tensor): mass at the body frame origin and the full symmetric inertia tensor about
    /// that origin in body axes (inertia only), weight through four gravity-only point
    /// masses at the vertices of a load tetrahedron, the 4th being `m - (c1 + c2 + c3)`.
    /// Parameters `[m, I_xx, I_xy, I_xz, I_yy, I_yz, I_zz, c1, c2, c3]`.
    PaperBodyFullInertia {
        /// Block name.
        name: String,
        /// Body index (its own inertia in the model is the known part, usually zero).
        body: usize,
        /// Frame indices of the four tetrahedron vertices.
        vertices: [usize; 4],
    },
    /// Viscous joint damping coefficients (`h` contains `d_k qdot_k`).
    JointDamping {
        /// Block name.
        name: String,
        /// Coordinates whose damping is uncertain.
        coordinates: Vec<usize>,
    },
    /// A band-limited multi-frequency Fourier linear combiner (supplement Eqs. 28-30): per
    /// channel (a coordinate), `u(t) = sum_i p_i sin(w_i t) + p_{i+eta} cos(w_i t)` in `h`.
    /// Parameters per channel: eta sine then eta cosine amplitudes.
    Bmflc {
        /// Block name.
        name: String,
        /// Coordinates the combiner acts on.
        coordinates: Vec<usize>,
        /// Angular frequencies (rad/s).
        frequencies: Vec<f64>,
        /// `true` (the paper's intent): regressor `[sin(w t); cos(w t)]`; `false` reproduces
        /// the reference code's defect of evaluating it at `t = 0`, i.e. `[0; 1]`.
        time_in_regressor: bool,
    },
}

/// Names of the paper-body parameters, in block order.
pub const PAPER_BODY_SUFFIXES: [&str; 7] = ["m", "phi_xx", "phi_yy", "phi_zz", "c1", "c2", "c3"];

/// Names of the full-inertia paper-body parameters, in block order (docs/models/tawe.md#hand-block).
pub const PAPER_BODY_FULL_SUFFIXES: [&str; 10] = [
    "m", "I_xx", "I_xy", "I_xz", "I_yy", "I_yz", "I_zz", "c1", "c2", "c3",
];

/// For each inertia entry of a full-inertia paper body (`I_xx, I_xy, I_xz, I_yy, I_yz,
/// I_zz`), its column among the ten standard parameters
/// `(m, mx, my, mz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz)` of the regressor.
pub const FULL_INERTIA_STANDARD_COLUMNS: [usize; 6] = [4, 5, 7, 6, 8, 9];

impl ParameterBlock {
    /// Block name.
    pub fn name(&self) -> &str {
        match self {
            Self::RigidBody { name, .. }
            | Self::PaperBody { name, .. }
            | Self::PaperBodyFullInertia { name, .. }
            | Self::JointDamping { name, .. }
            | Self::Bmflc { name, .. } => name,
        }
    }

    /// Number of parameters of the block.
    pub fn len(&self) -> usize {
        match self {
            Self::RigidBody { .. } => 10,
            Self::PaperBody { .. } => 7,
            Self::PaperBodyFullInertia { .. } => 10,
            Self::JointDamping { coordinates, .. } => coordinates.len(),
            Self::Bmflc {
                coordinates,
                frequencies,
                ..
            } => 2 * frequencies.len() * coordinates.len(),
        }
    }

    /// Whether the block has no parameters.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Names of the block's parameters (`<block>.<parameter>`).
    pub fn parameter_names(&self, model: &Model) -> Vec<String> {
        let n = self.name();
        match self {
            Self::RigidBody { .. } => PARAMETER_SUFFIXES
                .iter()
                .map(|s| format!("{n}.{s}"))
                .collect(),
            Self::PaperBody { .. } => PAPER_BODY_SUFFIXES
                .iter()
                .map(|s| format!("{n}.{s}"))
                .collect(),
            Self::PaperBodyFullInertia { .. } => PAPER_BODY_FULL_SUFFIXES
                .iter()
                .map(|s| format!("{n}.{s}"))
                .collect(),
            Self::JointDamping { coordinates, .. } => {
                let joints = model.coordinate_names();
                coordinates
                    .iter()
                    .map(|&c| format!("{n}.{}", joints[c]))
                    .collect()
            }
            Self::Bmflc {
                coordinates,
                frequencies,
                ..
            } => {
                let joints = model.coordinate_names();
                let mut v = Vec::new();
                for &c in coordinates {
                    for kind in ["sin", "cos"] {
                        for w in frequencies {
                            v.push(format!(
                                "{n}.{}.{kind}{:.4}Hz",
                                joints[c],
                                w / std::f64::consts::TAU
                            ));
                        }
                    }
                }
                v
            }
        }
    }

    /// Checks the block against the model.
    pub fn validate(&self, model: &Model) -> Result<()> {
        let bad = |m: String| ControlError::Block {
            block: self.name().to_string(),
            message: m,
        };
        match self {
            Self::RigidBody { body, .. } => {
                if *body >= model.nbodies() {
                    return Err(bad(format!("body index {body} out of range")));
                }
            }
            Self::PaperBody { body, vertices, .. }
            | Self::PaperBodyFullInertia { body, vertices, .. } => {
                if *body >= model.nbodies() {
                    return Err(bad(format!("body index {body} out of range")));
                }
                for &v in vertices {
                    let Some(f) = model.frames().get(v) else {
                        return Err(bad(format!("vertex frame index {v} out of range")));
                    };
                    if model.frame_support(v) != model.support(*body) {
                        return Err(bad(format!(
                            "vertex frame '{}' does not move rigidly with body '{}'",
                            f.name,
                            model.bodies()[*body].name
                        )));
                    }
                }
            }
            Self::JointDamping { coordinates, .. } | Self::Bmflc { coordinates, .. } => {
                if let Some(c) = coordinates.iter().find(|&&c| c >= model.nq()) {
                    return Err(bad(format!(
                        "coordinate {c} out of range (n_q = {})",
                        model.nq()
                    )));
                }
                if let Self::Bmflc { frequencies, .. } = self {
                    if frequencies.is_empty()
                        || frequencies.iter().any(|w| !w.is_finite() || *w <= 0.0)
                    {
                        return Err(bad("frequencies must be finite and > 0".into()));
                    }
                }
            }
        }
        Ok(())
    }

    /// The inertia a paper-body or rigid-body parameter vector represents (for the reference
    /// controller and for building plants); `None` for other blocks.
    pub fn inertia_of(&self, p: &[f64]) -> Option<SpatialInertia> {
        match self {
            Self::RigidBody { .. } => {
                let mut a = [0.0; 10];
                a.copy_from_slice(&p[..10]);
                Some(SpatialInertia::from_parameters(&a))
            }
            Self::PaperBody { .. } => Some(SpatialInertia {
                mass: p[0],
                first_moment: Vector3::zeros(),
                rotational: Matrix3::from_diagonal(&Vector3::new(p[1], p[2], p[3])),
            }),
            Self::PaperBodyFullInertia { .. } => Some(SpatialInertia {
                mass: p[0],
                first_moment: Vector3::zeros(),
                rotational: Matrix3::new(p[1], p[2], p[3], p[2], p[4], p[5], p[3], p[5], p[6]),
            }),
            _ => None,
        }
    }

    /// The four tetrahedron vertex masses `[c1, c2, c3, m - c1 - c2 - c3]` of a paper body.
    pub fn vertex_masses(p: &[f64]) -> [f64; 4] {
        [p[4], p[5], p[6], p[0] - p[4] - p[5] - p[6]]
    }

    /// The four tetrahedron vertex masses `[c1, c2, c3, m - c1 - c2 - c3]` of a
    /// full-inertia paper body (parameters in the order of [`PAPER_BODY_FULL_SUFFIXES`]).
    pub fn full_body_vertex_masses(p: &[f64]) -> [f64; 4] {
        [p[7], p[8], p[9], p[0] - p[7] - p[8] - p[9]]
    }

    /// Index (within the block) of the first tetrahedron parameter `c1` of a paper body
    /// (4) or a full-inertia paper body (7); `None` for other blocks.
    pub fn first_vertex_parameter(&self) -> Option<usize> {
        match self {
            Self::PaperBody { .. } => Some(4),
            Self::PaperBodyFullInertia { .. } => Some(7),
            _ => None,
        }
    }

    /// The true parameters of a rigid-body block when `plant` holds the true inertia of its
    /// body and `controller` the nominal one (the known part): the ten standard parameters
    /// of their difference, `pi_plant - pi_controller`, so that the controller's model plus
    /// `J_p^T p` is the plant (Eq. 16). `None` for other blocks (their parameters are not
    /// the body's standard parameters).
    pub fn true_offset(&self, plant: &Model, controller: &Model) -> Option<Vec<f64>> {
        let Self::RigidBody { body, .. } = self else {
            return None;
        };
        let truth = plant.bodies().get(*body)?.inertia.parameters();
        let nominal = controller.bodies().get(*body)?.inertia.parameters();
        Some(truth.iter().zip(&nominal).map(|(t, n)| t - n).collect())
    }

    /// The tetrahedron vertex frames of a paper body of either form; `None` otherwise.
    pub fn tetrahedron_vertices(&self) -> Option<&[usize; 4]> {
        match self {
            Self::PaperBody { vertices, .. } | Self::PaperBodyFullInertia { vertices, .. } => {
                Some(vertices)
            }
            _ => None,
        }
    }
}

/// The controller's model and blocks of one description (paper Eq. 3): `model` with the
/// inertia of every uncertain body replaced by its entry's `nominal`
/// ([`iorac_dynamics::model_file::Nominal`]: `"zero"`, `"model"` (default) or given
/// numbers), and the blocks of `entries` ([`blocks_from_entries`]). With `nominal = "zero"`
/// one URDF is both the plant (true values) and the controller's model; the true parameters
/// of a rigid-body block are then [`ParameterBlock::true_offset`]. `source` names the file in
/// errors.
pub fn controller_from_entries(
    model: &Model,
    entries: &[iorac_dynamics::model_file::UncertainEntry],
    bmflc_time_in_regressor: bool,
    source: &str,
) -> Result<(Model, Vec<ParameterBlock>)> {
    let blocks = blocks_from_entries(model, entries, bmflc_time_in_regressor)?;
    let controller = iorac_dynamics::model_file::controller_model(model, entries, source)?;
    Ok((controller, blocks))
}

/// Turns the `[[uncertain]]` entries of a model file into parameter blocks of `model`.
/// `bmflc_time_in_regressor` selects the paper's BMFLC (true) or the reference's time-less
/// variant (false). Errors name the entry and what is allowed.
pub fn blocks_from_entries(
    model: &Model,
    entries: &[iorac_dynamics::model_file::UncertainEntry],
    bmflc_time_in_regressor: bool,
) -> Result<Vec<ParameterBlock>> {
    let mut blocks = Vec::with_capacity(entries.len());
    for e in entries {
        let bad = |m: String| ControlError::Block {
            block: e.name.clone(),
            message: m,
        };
        let body = || -> Result<usize> {
            let name = e
                .body
                .as_deref()
                .ok_or_else(|| bad(format!("kind '{}' needs `body`", e.kind)))?;
            model.body_index(name).map_err(|_| {
                if let Some(link) = model.merged_links().iter().find(|l| l.name == name) {
                    let into = link.body.map_or("the world".to_string(), |b| {
                        format!("body '{}'", model.bodies()[b].name)
                    });
                    return bad(format!(
                        "'{name}' is a link on a fixed joint, merged into {into}; keep it a body \
                         (keep_links in a model file, UrdfOptions::keep_links) to make it uncertain"
                    ));
                }
                let names: Vec<&str> = model.bodies().iter().map(|b| b.name.as_str()).collect();
                bad(format!(
                    "the model has no body '{name}'; bodies: {}",
                    names.join(", ")
                ))
            })
        };
        let joints = || -> Result<Vec<usize>> {
            let j = e
                .joints
                .as_ref()
                .ok_or_else(|| bad(format!("kind '{}' needs `joints`", e.kind)))?;
            j.iter()
                .map(|n| {
                    model.coordinate_index(n).map_err(|_| {
                        bad(format!(
                            "the model has no moving joint '{n}'; joints: {}",
                            model.coordinate_names().join(", ")
                        ))
                    })
                })
                .collect()
        };
        let block = match e.kind.as_str() {
            "rigid_body" => ParameterBlock::RigidBody {
                name: e.name.clone(),
                body: body()?,
            },
            "paper_body" | "paper_body_full" => {
                let v = e.vertices.as_ref().ok_or_else(|| {
                    bad(format!("kind '{}' needs `vertices` (4 frames)", e.kind))
                })?;
                if v.len() != 4 {
                    return Err(bad(format!(
                        "`vertices` has {} frames, a load tetrahedron needs 4",
                        v.len()
                    )));
                }
                let mut vertices = [0; 4];
                for (k, n) in v.iter().enumerate() {
                    vertices[k] = model.frame_index(n).map_err(|_| {
                        bad(format!("the model has no frame '{n}' (vertex {})", k + 1))
                    })?;
                }
                if e.kind == "paper_body" {
                    ParameterBlock::PaperBody {
                        name: e.name.clone(),
                        body: body()?,
                        vertices,
                    }
                } else {
                    ParameterBlock::PaperBodyFullInertia {
                        name: e.name.clone(),
                        body: body()?,
                        vertices,
                    }
                }
            }
            "joint_damping" => ParameterBlock::JointDamping {
                name: e.name.clone(),
                coordinates: joints()?,
            },
            "bmflc" => ParameterBlock::Bmflc {
                name: e.name.clone(),
                coordinates: joints()?,
                frequencies: e
                    .frequencies_hz
                    .as_ref()
                    .ok_or_else(|| bad("kind 'bmflc' needs `frequencies_hz`".into()))?
                    .iter()
                    .map(|f| f * std::f64::consts::TAU)
                    .collect(),
                time_in_regressor: bmflc_time_in_regressor,
            },
            other => {
                return Err(bad(format!(
                    "unknown kind '{other}'; allowed: paper_body, paper_body_full, rigid_body, joint_damping, bmflc"
                )))
            }
        };
        block.validate(model)?;
        blocks.push(block);
    }
    Ok(blocks)
}
