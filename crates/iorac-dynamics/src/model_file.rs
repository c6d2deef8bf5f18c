//! TOML model descriptions: builds a [`Model`] (the tree of paper Eq. 1 with its inertial
//! data, frames, point weights and damping) from a data file, optionally starting from a
//! URDF, so that models are data files, not code.
//!
//! # Schema
//!
//! Every table rejects unknown keys (the error names the key, the file and the line).
//!
//! ```toml
//! urdf = "arm.urdf"            # optional: start from a URDF (path relative to this file)
//! merge_fixed_links = true     # optional: fold URDF links on fixed joints into their bodies
//! keep_links = ["sensor"]      # optional: URDF links on fixed joints kept as bodies
//! allow_nonphysical_inertia = false  # optional: load non-physical URDF inertias, warning
//! gravity = [0.0, 0.0, -9.81]  # optional, world coordinates (m/s^2); default (0, 0, -9.81)
//! validate_inertia = true      # optional; false accepts partial or indefinite [[bodies]]
//!
//! [[bodies]]                   # appended after the URDF bodies, parents before children
//! name = "link1"
//! parent = "base"              # optional; omitted (or the URDF root link) = the world
//! joint = "q1"                 # optional joint name; default "<name>_joint"
//! type = "revolute"            # "revolute" | "prismatic" | "fixed"
//! axis = [0.0, 1.0, 0.0]       # required for (and only allowed with) a moving joint
//! limit = { lower = -1.5, upper = 1.5, velocity = 2.0, effort = 40.0 }  # optional, moving
//!                              # joints; each key optional (omitted: no limit)
//! xyz = [0.0, 0.0, 0.0]        # joint-frame origin in the parent frame at q = 0 (default 0)
//! rpy = [0.0, 0.0, 0.0]        # joint-frame rotation, R = Rz(yaw) Ry(pitch) Rx(roll)
//! mass = 1.0                   # kg, default 0
//! com = [0.0, 0.0, 0.0]        # centre of mass, body coordinates (default 0)
//! inertia = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]   # ixx, ixy, ixz, iyy, iyz, izz (default 0)
//! inertia_about = "com"        # "com" (URDF-like, default) or "origin" (body frame origin)
//! gravity = true               # whether the body's own weight acts (default true)
//! damping = 0.0                # joint viscous damping (N m s/rad, N s/m), moving joints only
//!
//! [[frames]]                   # named frames fixed on bodies
//! name = "tool"
//! body = "link1"
//! xyz = [0.0, 0.0, 0.0]
//! rpy = [0.0, 0.0, 0.0]
//!
//! [[point_weights]]            # gravity-only point mass at a frame origin (may be < 0)
//! frame = "tool"
//! mass = 0.5
//!
//! [[body_overrides]]           # adjust bodies imported from the URDF
//! name = "link1"
//! gravity = false              # optional
//! damping = 0.1                # optional, moving joints only
//! ```
//!
//! The inertia tensor is symmetric; with `inertia_about = "com"` it is taken about the centre
//! of mass in body axes and moved to the body origin by the parallel-axis theorem
//! ([`SpatialInertia::from_com`]); with `"origin"` it is already the rotational inertia
//! about the body frame origin in body axes, and `com` only sets the first moment `m c`.
//!
//! Sections are applied in the order URDF, `body_overrides`, `bodies`, `frames`,
//! `point_weights`; then the URDF links on fixed joints are merged into the bodies they are
//! fixed to ([`Model::merge_fixed_links`], unless `merge_fixed_links = false`). A URDF link
//! stays a body when it is listed in `keep_links`, named by `[[body_overrides]]` or by an
//! `[[uncertain]]` entry's `body`; `[[bodies]]` entries are never merged. Frames,
//! `[[bodies]]` and point weights may refer to a merged link by name: they move with it.
//! Every problem is a [`DynamicsError::ModelFile`] whose `location` names the file and the
//! entry (problems inside the URDF are [`DynamicsError::Urdf`] errors naming the URDF
//! file). A file over [`crate::input::MAX_MODEL_FILE_BYTES`] or nested deeper than
//! [`crate::input::MAX_NESTING_DEPTH`] is refused, and so is a model of more than
//! [`crate::model::MAX_BODIES`] bodies. Values are bounded: masses (bodies, point
//! weights) at most [`MAX_MASS_KG`] in magnitude, lengths (`xyz`, `com`, frame placements)
//! at most [`MAX_LENGTH_M`], inertia entries at most [`MAX_INERTIA_KGM2`], `|gravity|` at
//! most [`MAX_GRAVITY`].
//!
//! # Closed chains
//!
//! Loop closures, scalar joint-space constraints and the independent coordinates of the
//! reduced model (paper Eq. 23; docs/models/tawe.md#constraints and #reduction) are optional sections, read by
//! [`load_constrained_model_file`] / [`build_constraints`] ([`load_model_file`] ignores them):
//!
//! ```toml
//! [[closures]]                 # frame coincidence (crate::constraints::FrameCoincidence)
//! name = "imu2"
//! frame_a = "ArmIMU2Frame"     # frames on different bodies
//! frame_b = "ExoIMU2Frame"
//! kind = "full"                # "full" (6 rows, default) | "position" | "orientation" (3)
//!                              # | "planar_position" (2: world x, y; planar mechanisms)
//!
//! [[joint_constraints]]        # scalar phi(q) = 0 (crate::constraints::JointConstraint)
//! name = "wrist_sp"
//! kind = "half_rotation_coupling"   # HalfRotationCoupling: joints (consecutive), gain
//! joints = ["rud", "sp", "fe"]
//! gain = 0.5
//!
//! [[joint_constraints]]
//! name = "gear"
//! kind = "linear"              # LinearCoupling: sum_k coefficients[k] q[joints[k]] = offset
//! joints = ["q1", "q2"]
//! coefficients = [1.0, -2.0]
//! offset = 0.0                 # optional, default 0
//!
//! [reduction]
//! independent = ["rud", "fe"]  # joint names, in q_r order
//! ```

use std::path::Path;

use nalgebra::{Matrix3, Vector3};
use serde::Deserialize;

use crate::constraints::{
    Coincidence, ConstraintSet, FrameCoincidence, HalfRotationCoupling, JointConstraint,
    LinearCoupling,
};
use crate::error::{DynamicsError, Result};
use crate::input::{
    check_nesting, number, one_line, read_text_file, toml_key_at, Syntax, MAX_MODEL_FILE_BYTES,
    MAX_NESTING_DEPTH,
};
use crate::model::{BodySpec, JointKind, JointLimits, Model, ModelBuilder};
use crate::model::{MAX_INERTIA_KGM2, MAX_LENGTH_M, MAX_MASS_KG};
use crate::reduction::Reduction;
use crate::spatial::{Pose, SpatialInertia};
use crate::urdf::{load_urdf_file, rotation_from_rpy, UrdfOptions};

/// The contents of a TOML model description (see the module documentation).
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelFile {
    /// URDF document to start from, relative to the TOML file's directory.
    pub urdf: Option<String>,
    /// Whether the URDF links on fixed joints are merged into their bodies; default `true`.
    pub merge_fixed_links: Option<bool>,
    /// URDF links on fixed joints kept as bodies.
    #[serde(default)]
    pub keep_links: Vec<String>,
    /// Whether non-physical URDF inertias load anyway (with a warning); default `false`.
    pub allow_nonphysical_inertia: Option<bool>,
    /// Gravity in world coordinates (m/s^2); default (0, 0, -9.81).
    pub gravity: Option<[f64; 3]>,
    /// Whether inertias must be physically consistent; default `true`.
    pub validate_inertia: Option<bool>,
    /// Bodies appended after the URDF bodies, parents first.
    #[serde(default)]
    pub bodies: Vec<BodyEntry>,
    /// Named frames fixed on bodies.
    #[serde(default)]
    pub frames: Vec<FrameEntry>,
    /// Gravity-only point masses at frame origins.
    #[serde(default)]
    pub point_weights: Vec<PointWeightEntry>,
    /// Adjustments of URDF bodies.
    #[serde(default)]
    pub body_overrides: Vec<BodyOverride>,
    /// Groups of uncertain parameters a controller adapts (paper Eq. 3). The dynamics model
    /// ignores them; `iorac_control::blocks::blocks_from_entries` turns them into blocks.
    #[serde(default)]
    pub uncertain: Vec<UncertainEntry>,
    /// Loop closures (frame coincidences, docs/models/tawe.md#constraints); see [`build_constraints`].
    #[serde(default)]
    pub closures: Vec<ClosureEntry>,
    /// Scalar joint-space constraints; see [`build_constraints`].
    #[serde(default)]
    pub joint_constraints: Vec<JointConstraintEntry>,
    /// Independent coordinates of the reduced model (paper Eq. 23).
    pub reduction: Option<ReductionEntry>,
}

/// What a `[[closures]]` entry makes coincide.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ClosureKind {
    /// Position and orientation (6 rows).
    #[default]
    Full,
    /// Origins only (3 rows).
    Position,
    /// Orientations only (3 rows).
    Orientation,
    /// Origins in the world x-y plane (2 rows), for planar mechanisms in that plane.
    PlanarPosition,
}

/// One `[[closures]]` entry: frames `frame_a` and `frame_b` coincide (a
/// [`FrameCoincidence`]).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClosureEntry {
    /// Constraint name (unique among closures and joint constraints).
    pub name: String,
    /// First frame.
    pub frame_a: String,
    /// Second frame (on another body).
    pub frame_b: String,
    /// Rows: full (default), position or orientation.
    #[serde(default)]
    pub kind: ClosureKind,
}

/// The formula of a `[[joint_constraints]]` entry.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JointConstraintKind {
    /// [`HalfRotationCoupling`] of consecutive joints (`joints`, `gain`).
    HalfRotationCoupling,
    /// [`LinearCoupling`] (`joints`, `coefficients`, `offset`).
    Linear,
}

/// One `[[joint_constraints]]` entry: a scalar joint-space constraint `phi(q) = 0`.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointConstraintEntry {
    /// Constraint name (unique among closures and joint constraints).
    pub name: String,
    /// Formula.
    pub kind: JointConstraintKind,
    /// Joints (coordinates) the formula uses.
    pub joints: Vec<String>,
    /// Gain `c_w` of a half-rotation coupling.
    pub gain: Option<f64>,
    /// Coefficients of a linear coupling (one per joint).
    pub coefficients: Option<Vec<f64>>,
    /// Offset of a linear coupling (default 0).
    pub offset: Option<f64>,
}

/// The `[reduction]` table: independent coordinates of the reduced model.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReductionEntry {
    /// Joint names of the independent coordinates, in `q_r` order.
    pub independent: Vec<String>,
}

/// A model with its constraints and (optionally) its independent coordinates, read from a
/// TOML model description.
#[derive(Clone, Debug)]
pub struct ConstrainedModel {
    /// The tree.
    pub model: Model,
    /// Closures and joint-space constraints, in file order (closures first).
    pub constraints: ConstraintSet,
    /// Independent coordinates of `[reduction]` (indices into `q`), if given.
    pub independent: Option<Vec<usize>>,
}

impl ConstrainedModel {
    /// The [`Reduction`] to the independent coordinates of `[reduction]`.
    pub fn reduction(&self) -> Result<Reduction> {
        let independent =
            self.independent
                .as_deref()
                .ok_or_else(|| DynamicsError::InvalidConstraint {
                    constraint: "reduction".into(),
                    reason: "the model file has no [reduction] table; add \
                         independent = [joint names]"
                        .into(),
                })?;
        Reduction::new(&self.model, self.constraints.clone(), independent)
    }
}

/// One `[[uncertain]]` entry: a group of uncertain parameters of the model (paper Eq. 3).
///
/// ```toml
/// [[uncertain]]
/// kind = "paper_body"        # "paper_body" | "rigid_body" | "joint_damping" | "bmflc"
/// name = "forearm"           # prefix of the parameter names
/// body = "forearm"           # paper_body, rigid_body
/// vertices = ["t1", "t2", "t3", "t4"]   # paper_body: the load-tetrahedron vertex frames
/// joints = ["q1", "q2"]      # joint_damping, bmflc
/// frequencies_hz = [3.0]     # bmflc
/// nominal = "zero"           # paper_body, rigid_body: the controller's known inertia of
///                            # the body, see [`Nominal`] (default "model")
/// ```
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UncertainEntry {
    /// Block kind.
    pub kind: String,
    /// Block name.
    pub name: String,
    /// Body carrying the parameters.
    pub body: Option<String>,
    /// Load-tetrahedron vertex frames.
    pub vertices: Option<Vec<String>>,
    /// Joints of a damping or BMFLC block.
    pub joints: Option<Vec<String>>,
    /// Frequencies of a BMFLC block (Hz).
    pub frequencies_hz: Option<Vec<f64>>,
    /// The controller's known (nominal) inertia of the body; `None` = [`Nominal::Model`].
    pub nominal: Option<Nominal>,
}

/// What the controller's model holds for the inertia of an uncertain body (the known part
/// of paper Eq. 3; the block's parameters are the rest). One description then serves as
/// the plant (true values) and, through [`controller_model`], as the controller's model.
///
/// ```toml
/// nominal = "zero"     # the controller knows nothing: the parameters are the whole inertia
/// nominal = "model"    # (default; "urdf" is the same) the description's own inertia is
///                      # known: the parameters are the offset from it
/// nominal = { mass = 1.2, com = [0.0, 0.0, 0.1], inertia = [0.01, 0.0, 0.0, 0.01, 0.0, 0.005] }
///                      # given numbers: kg, m (body frame), kg m^2 about the centre of
///                      # mass in body axes (ixx, ixy, ixz, iyy, iyz, izz), like a URDF
/// ```
#[derive(Clone, Debug, Default, PartialEq)]
pub enum Nominal {
    /// No known inertia: the controller's model has a massless body.
    Zero,
    /// The model's own inertia (from the URDF or `[[bodies]]`) is the known part.
    #[default]
    Model,
    /// The given inertia (about the body frame origin, body axes) is the known part.
    Inertia(SpatialInertia),
}

impl Nominal {
    /// The controller's inertia of a body whose description holds `model_value`.
    pub fn inertia(&self, model_value: &SpatialInertia) -> SpatialInertia {
        match self {
            Nominal::Zero => SpatialInertia::zero(),
            Nominal::Model => *model_value,
            Nominal::Inertia(i) => *i,
        }
    }
}

/// The table form of a [`Nominal`].
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct NominalTable {
    mass: f64,
    #[serde(default)]
    com: [f64; 3],
    #[serde(default)]
    inertia: [f64; 6],
}

impl<'de> Deserialize<'de> for Nominal {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        use serde::de::Error;
        let value = toml::Value::deserialize(d)?;
        match value {
            toml::Value::String(s) => match s.as_str() {
                "zero" => Ok(Nominal::Zero),
                "model" | "urdf" => Ok(Nominal::Model),
                other => Err(D::Error::custom(format!(
                    "nominal = \"{other}\" is unknown; allowed: \"zero\", \"model\" (or \
                     \"urdf\"), or a table {{ mass, com, inertia }}"
                ))),
            },
            toml::Value::Table(t) => {
                let table: NominalTable =
                    toml::Value::Table(t)
                        .try_into()
                        .map_err(|e: toml::de::Error| {
                            D::Error::custom(format!("nominal: {}", e.message()))
                        })?;
                let [ixx, ixy, ixz, iyy, iyz, izz] = table.inertia;
                let tensor = Matrix3::new(ixx, ixy, ixz, ixy, iyy, iyz, ixz, iyz, izz);
                Ok(Nominal::Inertia(SpatialInertia::from_com(
                    table.mass,
                    Vector3::from(table.com),
                    tensor,
                )))
            }
            other => Err(D::Error::custom(format!(
                "nominal = {other} is not allowed; give \"zero\", \"model\" or a table \
                 {{ mass, com, inertia }}"
            ))),
        }
    }
}

/// The controller's model of a description: `model` with the inertia of every uncertain
/// body of `entries` replaced by its entry's [`Nominal`] (entries without `body` are left
/// alone). `source` names the file in errors. With `nominal = "zero"` on the uncertain
/// links, one URDF is both the plant and the controller's model.
pub fn controller_model(model: &Model, entries: &[UncertainEntry], source: &str) -> Result<Model> {
    let mut out = model.clone();
    for (k, e) in entries.iter().enumerate() {
        let at = format!("{source}, uncertain[{k}] '{}'", e.name);
        let Some(nominal) = &e.nominal else {
            continue;
        };
        let Some(body) = &e.body else {
            return Err(DynamicsError::ModelFile {
                location: at,
                message: format!(
                    "nominal is given, but kind '{}' has no body; nominal applies to \
                     paper_body and rigid_body entries",
                    e.kind
                ),
            });
        };
        let b = out.body_index(body).map_err(|_| DynamicsError::ModelFile {
            location: at.clone(),
            message: format!(
                "the model has no body '{body}' (a link merged into its body is a frame; keep \
                 it with keep_links)"
            ),
        })?;
        let inertia = nominal.inertia(&out.bodies()[b].inertia);
        out = out
            .with_body_inertia(b, inertia)
            .map_err(|e| DynamicsError::ModelFile {
                location: format!("{at} nominal"),
                message: e.to_string(),
            })?;
    }
    Ok(out)
}

/// The joint of a [`BodyEntry`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum JointType {
    /// One rotational degree of freedom about `axis`.
    Revolute,
    /// One translational degree of freedom along `axis`.
    Prismatic,
    /// Rigidly fixed to the parent.
    Fixed,
}

/// The `limit` table of a moving [`BodyEntry`]: each omitted key means no limit.
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LimitEntry {
    /// Lowest coordinate (rad or m).
    pub lower: Option<f64>,
    /// Highest coordinate (rad or m).
    pub upper: Option<f64>,
    /// Largest |qdot| (rad/s or m/s).
    pub velocity: Option<f64>,
    /// Largest |tau| (N m or N).
    pub effort: Option<f64>,
}

impl LimitEntry {
    /// The [`JointLimits`] of this table.
    pub fn limits(&self) -> JointLimits {
        let u = JointLimits::unlimited();
        JointLimits {
            lower: self.lower.unwrap_or(u.lower),
            upper: self.upper.unwrap_or(u.upper),
            velocity: self.velocity.unwrap_or(u.velocity),
            effort: self.effort.unwrap_or(u.effort),
        }
    }
}

/// The reference point of a [`BodyEntry`]'s inertia tensor.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum InertiaAbout {
    /// About the centre of mass, body axes (URDF convention).
    #[default]
    Com,
    /// About the body frame origin, body axes.
    Origin,
}

/// One `[[bodies]]` entry: a body, its joint to the parent and its inertial data.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyEntry {
    /// Body name (unique).
    pub name: String,
    /// Parent body; `None` (or the URDF root link) attaches the body to the world.
    pub parent: Option<String>,
    /// Joint name; default `<name>_joint`.
    pub joint: Option<String>,
    /// Joint type.
    #[serde(rename = "type")]
    pub joint_type: JointType,
    /// Joint axis in the joint frame (required for moving joints only).
    pub axis: Option<[f64; 3]>,
    /// Joint limits (moving joints only).
    pub limit: Option<LimitEntry>,
    /// Joint-frame origin in the parent frame at q = 0 (m).
    #[serde(default)]
    pub xyz: [f64; 3],
    /// Joint-frame roll, pitch, yaw (rad), `R = Rz(yaw) Ry(pitch) Rx(roll)`.
    #[serde(default)]
    pub rpy: [f64; 3],
    /// Mass (kg).
    #[serde(default)]
    pub mass: f64,
    /// Centre of mass in body coordinates (m).
    #[serde(default)]
    pub com: [f64; 3],
    /// Inertia tensor `[ixx, ixy, ixz, iyy, iyz, izz]` (kg m^2).
    #[serde(default)]
    pub inertia: [f64; 6],
    /// Reference point of `inertia`.
    #[serde(default)]
    pub inertia_about: InertiaAbout,
    /// Whether the body's own weight acts; default `true`.
    pub gravity: Option<bool>,
    /// Joint viscous damping (N m s/rad or N s/m); moving joints only.
    pub damping: Option<f64>,
}

/// One `[[frames]]` entry: a named frame fixed on a body.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameEntry {
    /// Frame name (unique).
    pub name: String,
    /// Body the frame is fixed to.
    pub body: String,
    /// Frame origin in body coordinates (m).
    #[serde(default)]
    pub xyz: [f64; 3],
    /// Frame roll, pitch, yaw relative to the body (rad).
    #[serde(default)]
    pub rpy: [f64; 3],
}

/// One `[[point_weights]]` entry: a gravity-only point mass at a frame origin.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointWeightEntry {
    /// Frame whose origin carries the weight.
    pub frame: String,
    /// Mass (kg); may be negative.
    pub mass: f64,
}

/// One `[[body_overrides]]` entry: settings changed on a body imported from the URDF.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyOverride {
    /// Name of the URDF body (its child link).
    pub name: String,
    /// New setting of the body's own weight.
    pub gravity: Option<bool>,
    /// New joint damping (moving joints only).
    pub damping: Option<f64>,
}

/// Reads a TOML model description and builds its [`Model`]; a `urdf` path is relative to
/// the file's directory. Errors name the file. Warnings (non-physical URDF inertias loaded
/// with `allow_nonphysical_inertia = true`) are dropped; see
/// [`load_model_file_with_warnings`].
pub fn load_model_file(path: &Path) -> Result<Model> {
    Ok(load_model_file_with_warnings(path)?.0)
}

/// [`load_model_file`] with the warnings of the import (one line each, naming the link).
pub fn load_model_file_with_warnings(path: &Path) -> Result<(Model, Vec<String>)> {
    let source = path.display().to_string();
    let text = read_model_text(path)?;
    let base_dir = path.parent().unwrap_or_else(|| Path::new("."));
    let file = parse_model_file(&text, &source)?;
    build_model_with_warnings(&file, &source, base_dir)
}

/// Largest magnitude of the `gravity` vector (m/s^2): about 100 times the Earth's.
pub const MAX_GRAVITY: f64 = 1e3;

/// The text of a model file, at most [`MAX_MODEL_FILE_BYTES`].
fn read_model_text(path: &Path) -> Result<String> {
    read_text_file(path, MAX_MODEL_FILE_BYTES).map_err(|message| DynamicsError::ModelFile {
        location: path.display().to_string(),
        message,
    })
}

/// Builds the [`Model`] of a TOML model description given as text. `source` names the
/// document in error messages; a `urdf` path is resolved relative to `base_dir`.
pub fn model_from_toml_str(text: &str, source: &str, base_dir: &Path) -> Result<Model> {
    let file = parse_model_file(text, source)?;
    build_model(&file, source, base_dir)
}

/// Parses (without building) a TOML model description; errors give the file and line.
pub fn parse_model_file(text: &str, source: &str) -> Result<ModelFile> {
    check_nesting(text, Syntax::Toml, MAX_NESTING_DEPTH).map_err(|e| DynamicsError::ModelFile {
        location: format!("{source}, line {}", e.line),
        message: e.to_string(),
    })?;
    toml::from_str::<ModelFile>(text).map_err(|e| {
        let (location, key) = match e.span() {
            Some(span) => {
                let start = span.start.min(text.len());
                let line = text[..start].matches('\n').count() + 1;
                (format!("{source}, line {line}"), toml_key_at(text, start))
            }
            None => (source.to_string(), None),
        };
        // the parser names the value's type, not its key: the key comes first
        let message = match key {
            Some(key) => format!("{key}: {}", one_line(e.message())),
            None => one_line(e.message()),
        };
        DynamicsError::ModelFile { location, message }
    })
}

/// Builds the [`Model`] of a parsed description (see the module documentation); warnings
/// are dropped (see [`build_model_with_warnings`]).
pub fn build_model(file: &ModelFile, source: &str, base_dir: &Path) -> Result<Model> {
    Ok(build_model_with_warnings(file, source, base_dir)?.0)
}

/// [`build_model`] with the warnings of the URDF import (one line each, naming the link).
pub fn build_model_with_warnings(
    file: &ModelFile,
    source: &str,
    base_dir: &Path,
) -> Result<(Model, Vec<String>)> {
    let err = |location: String, message: String| DynamicsError::ModelFile {
        location: format!("{source}, {location}"),
        message,
    };
    let gravity = match file.gravity {
        Some(g) => {
            if g.iter().any(|x| !x.is_finite()) {
                return Err(err(
                    "gravity".into(),
                    format!("{g:?} is not finite; give three finite numbers (m/s^2)"),
                ));
            }
            let magnitude = Vector3::from(g).norm();
            if magnitude > MAX_GRAVITY {
                return Err(err(
                    "gravity".into(),
                    format!(
                        "|g| = {} m/s^2 is implausible; at most 1e3 m/s^2 (about 100 g) is \
                         accepted",
                        number(magnitude)
                    ),
                ));
            }
            Some(Vector3::from(g))
        }
        None => None,
    };
    let mut builder = ModelBuilder::new().validate_inertia(file.validate_inertia.unwrap_or(true));
    let mut urdf_root: Option<String> = None;
    let mut warnings = Vec::new();

    if let Some(urdf) = &file.urdf {
        let path = base_dir.join(urdf);
        // Imported unmerged: the model file's own entries may refer to any link; the merge
        // comes last.
        let options = UrdfOptions {
            merge_fixed_links: false,
            keep_links: Vec::new(),
            allow_nonphysical_inertia: file.allow_nonphysical_inertia.unwrap_or(false),
        };
        let imported = load_urdf_file(&path, &options)?;
        urdf_root = Some(imported.root_link.clone());
        warnings = imported.warnings;
        builder = builder.gravity(imported.model.gravity());
        replay_urdf(&mut builder, &imported.model, &file.body_overrides, &err)?;
        for name in &file.keep_links {
            if imported.model.body_index(name).is_err() {
                return Err(err(
                    "keep_links".into(),
                    format!("'{name}' is not a link of the URDF (other than its root)"),
                ));
            }
        }
    } else {
        if let Some(o) = file.body_overrides.first() {
            return Err(err(
                format!("body_overrides '{}'", o.name),
                "body_overrides adjust URDF bodies, but the file has no urdf key; \
                 set gravity and damping on [[bodies]] directly"
                    .into(),
            ));
        }
        for (key, given) in [
            ("keep_links", !file.keep_links.is_empty()),
            ("merge_fixed_links", file.merge_fixed_links.is_some()),
            (
                "allow_nonphysical_inertia",
                file.allow_nonphysical_inertia.is_some(),
            ),
        ] {
            if given {
                return Err(err(
                    key.into(),
                    format!("{key} applies to the links of a URDF, but the file has no urdf key"),
                ));
            }
        }
    }
    if let Some(g) = gravity {
        builder = builder.gravity(g);
    }

    for (k, b) in file.bodies.iter().enumerate() {
        let at = format!("bodies[{k}] '{}'", b.name);
        let parent = match &b.parent {
            None => None,
            Some(p) if Some(p) == urdf_root.as_ref() => None,
            Some(p) => {
                if builder.body_index(p).is_err() {
                    return Err(err(
                        at,
                        format!(
                            "parent '{p}' is not a body defined before it (URDF bodies or \
                             earlier [[bodies]]); omit parent to attach the body to the world"
                        ),
                    ));
                }
                Some(p.as_str())
            }
        };
        let joint = match (b.joint_type, b.axis) {
            (JointType::Revolute, Some(a)) => JointKind::Revolute {
                axis: Vector3::from(a),
            },
            (JointType::Prismatic, Some(a)) => JointKind::Prismatic {
                axis: Vector3::from(a),
            },
            (JointType::Revolute | JointType::Prismatic, None) => {
                return Err(err(
                    at,
                    "a revolute or prismatic joint needs axis = [x, y, z] (joint-frame \
                     coordinates)"
                        .into(),
                ))
            }
            (JointType::Fixed, None) => JointKind::Fixed,
            (JointType::Fixed, Some(_)) => {
                return Err(err(
                    at,
                    "axis is only allowed for a revolute or prismatic joint; remove it for a \
                     fixed joint"
                        .into(),
                ))
            }
        };
        if b.joint_type == JointType::Fixed && (b.damping.is_some() || b.limit.is_some()) {
            return Err(err(
                at,
                "damping and limit are only allowed for a revolute or prismatic joint; a fixed \
                 joint does not move"
                    .into(),
            ));
        }
        if let Some(message) = implausible(b) {
            return Err(err(at, message));
        }
        let spec = BodySpec {
            name: b.name.clone(),
            parent: parent.map(str::to_string),
            joint_name: b
                .joint
                .clone()
                .unwrap_or_else(|| format!("{}_joint", b.name)),
            joint,
            placement: pose(b.xyz, b.rpy),
            inertia: body_inertia(b),
            gravity_enabled: b.gravity.unwrap_or(true),
            damping: b.damping.unwrap_or(0.0),
            limits: b.limit.map_or_else(JointLimits::unlimited, |l| l.limits()),
        };
        builder
            .add_body(spec)
            .map_err(|e| err(at.clone(), e.to_string()))?;
    }

    for (k, f) in file.frames.iter().enumerate() {
        let at = format!("frames[{k}] '{}'", f.name);
        if builder.body_index(&f.body).is_err() {
            return Err(err(
                at,
                format!(
                    "body '{}' does not exist; frames must be fixed on a URDF body or a \
                     [[bodies]] entry",
                    f.body
                ),
            ));
        }
        builder
            .add_frame(&f.name, &f.body, pose(f.xyz, f.rpy))
            .map_err(|e| err(at, e.to_string()))?;
    }

    for (k, w) in file.point_weights.iter().enumerate() {
        let at = format!("point_weights[{k}] (frame '{}')", w.frame);
        builder
            .add_point_weight(&w.frame, w.mass)
            .map_err(|e| err(at, e.to_string()))?;
    }
    let model = builder.build();
    if file.urdf.is_none() || !file.merge_fixed_links.unwrap_or(true) {
        return Ok((model, warnings));
    }
    // Kept as bodies: [[bodies]] entries, keep_links, overridden and uncertain bodies.
    let mut keep: Vec<&str> = file.bodies.iter().map(|b| b.name.as_str()).collect();
    keep.extend(file.keep_links.iter().map(String::as_str));
    keep.extend(file.body_overrides.iter().map(|o| o.name.as_str()));
    keep.extend(
        file.uncertain
            .iter()
            .filter_map(|u| u.body.as_deref())
            .filter(|b| model.body_index(b).is_ok()),
    );
    let model = model
        .merge_fixed_links(&keep)
        .map_err(|e| err("keep_links".into(), e.to_string()))?;
    Ok((model, warnings))
}

/// Re-adds the bodies, frames and point weights of an imported URDF model to `builder`,
/// with the overrides applied.
fn replay_urdf(
    builder: &mut ModelBuilder,
    imported: &Model,
    overrides: &[BodyOverride],
    err: &dyn Fn(String, String) -> DynamicsError,
) -> Result<()> {
    for (k, o) in overrides.iter().enumerate() {
        let at = format!("body_overrides[{k}] '{}'", o.name);
        let Some(body) = imported.bodies().iter().find(|b| b.name == o.name) else {
            return Err(err(
                at,
                format!("the URDF has no body (child link) '{}'", o.name),
            ));
        };
        if o.damping.is_some() && body.joint.coordinate.is_none() {
            return Err(err(
                at,
                format!(
                    "damping given, but the joint '{}' of body '{}' is fixed; damping applies \
                     to revolute and prismatic joints only",
                    body.joint.name, body.name
                ),
            ));
        }
    }
    let bodies = imported.bodies();
    for body in bodies {
        let mut spec = BodySpec {
            name: body.name.clone(),
            parent: body.parent.map(|p| bodies[p].name.clone()),
            joint_name: body.joint.name.clone(),
            joint: body.joint.kind,
            placement: body.placement,
            inertia: body.inertia,
            gravity_enabled: body.gravity_enabled,
            damping: body
                .joint
                .coordinate
                .and_then(|c| imported.damping().get(c).copied())
                .unwrap_or(0.0),
            limits: body
                .joint
                .coordinate
                .and_then(|c| imported.joint_limits().get(c).copied())
                .unwrap_or_default(),
        };
        for o in overrides.iter().filter(|o| o.name == body.name) {
            if let Some(g) = o.gravity {
                spec.gravity_enabled = g;
            }
            if let Some(d) = o.damping {
                spec.damping = d;
            }
        }
        let at = format!("urdf body '{}'", body.name);
        builder.add_body(spec).map_err(|e| err(at, e.to_string()))?;
    }
    for f in imported.frames() {
        let added = match f.body {
            Some(b) => builder.add_frame(&f.name, &bodies[b].name, f.placement),
            None => builder.add_world_frame(&f.name, f.placement),
        };
        added.map_err(|e| err(format!("urdf frame '{}'", f.name), e.to_string()))?;
    }
    for w in imported.point_weights() {
        let frame = &imported.frames()[w.frame].name;
        builder
            .add_point_weight(frame, w.mass)
            .map_err(|e| err(format!("urdf point weight '{frame}'"), e.to_string()))?;
    }
    Ok(())
}

/// The placement of translation `xyz` and fixed-axis angles `rpy`.
fn pose(xyz: [f64; 3], rpy: [f64; 3]) -> Pose {
    Pose::new(
        rotation_from_rpy(rpy[0], rpy[1], rpy[2]),
        Vector3::from(xyz),
    )
}

/// The spatial inertia of a body entry (about the body frame origin, body axes).
/// What is not finite or implausibly large in a `[[bodies]]` entry, if anything: a mass over
/// [`MAX_MASS_KG`], a coordinate of `xyz` or `com` over [`MAX_LENGTH_M`], an inertia entry
/// over [`MAX_INERTIA_KGM2`].
fn implausible(b: &BodyEntry) -> Option<String> {
    let bad = |v: &[f64], limit: f64| {
        v.iter()
            .copied()
            .find(|x| !(x.is_finite() && x.abs() <= limit))
    };
    if let Some(m) = bad(&[b.mass], MAX_MASS_KG) {
        return Some(format!(
            "mass = {} kg is not accepted; masses are finite and at most 1e6 kg",
            number(m)
        ));
    }
    for (key, v) in [("xyz", &b.xyz), ("com", &b.com)] {
        if let Some(x) = bad(v, MAX_LENGTH_M) {
            return Some(format!(
                "{key} holds {} m; lengths are finite and at most 1e3 m",
                number(x)
            ));
        }
    }
    bad(&b.inertia, MAX_INERTIA_KGM2).map(|x| {
        format!(
            "inertia holds {} kg m^2; entries are finite and at most 1e12 kg m^2",
            number(x)
        )
    })
}

fn body_inertia(b: &BodyEntry) -> SpatialInertia {
    let [ixx, ixy, ixz, iyy, iyz, izz] = b.inertia;
    let tensor = Matrix3::new(ixx, ixy, ixz, ixy, iyy, iyz, ixz, iyz, izz);
    let com = Vector3::from(b.com);
    match b.inertia_about {
        InertiaAbout::Com => SpatialInertia::from_com(b.mass, com, tensor),
        InertiaAbout::Origin => SpatialInertia {
            mass: b.mass,
            first_moment: com * b.mass,
            rotational: tensor,
        },
    }
}

/// Reads a TOML model description with its `[[closures]]`, `[[joint_constraints]]` and
/// `[reduction]` sections (see the module documentation).
pub fn load_constrained_model_file(path: &Path) -> Result<ConstrainedModel> {
    let source = path.display().to_string();
    let text = read_model_text(path)?;
    let base_dir = path.parent().unwrap_or_else(|| Path::new("."));
    constrained_model_from_toml_str(&text, &source, base_dir)
}

/// [`load_constrained_model_file`] for a document given as text (`source` names it in
/// errors; a `urdf` path is resolved relative to `base_dir`).
pub fn constrained_model_from_toml_str(
    text: &str,
    source: &str,
    base_dir: &Path,
) -> Result<ConstrainedModel> {
    let file = parse_model_file(text, source)?;
    let model = build_model(&file, source, base_dir)?;
    let (constraints, independent) = build_constraints(&file, &model, source)?;
    Ok(ConstrainedModel {
        model,
        constraints,
        independent,
    })
}

/// The constraint set of the `[[closures]]` and `[[joint_constraints]]` sections (closures
/// first, each in file order) and the independent coordinates of `[reduction]`, for the
/// `model` built from the same file.
pub fn build_constraints(
    file: &ModelFile,
    model: &Model,
    source: &str,
) -> Result<(ConstraintSet, Option<Vec<usize>>)> {
    let err = |location: String, message: String| DynamicsError::ModelFile {
        location: format!("{source}, {location}"),
        message,
    };
    let mut set = ConstraintSet::new(model);
    for (k, c) in file.closures.iter().enumerate() {
        let at = format!("closures[{k}] '{}'", c.name);
        let kind = match c.kind {
            ClosureKind::Full => Coincidence::Full,
            ClosureKind::Position => Coincidence::Position,
            ClosureKind::PlanarPosition => Coincidence::PlanarPosition,
            ClosureKind::Orientation => Coincidence::Orientation,
        };
        let closure = FrameCoincidence::new(model, &c.name, &c.frame_a, &c.frame_b, kind)
            .map_err(|e| err(at.clone(), e.to_string()))?;
        set.push(closure).map_err(|e| err(at, e.to_string()))?;
    }
    for (k, c) in file.joint_constraints.iter().enumerate() {
        let at = format!("joint_constraints[{k}] '{}'", c.name);
        let joints: Vec<&str> = c.joints.iter().map(String::as_str).collect();
        let pushed = match c.kind {
            JointConstraintKind::HalfRotationCoupling => {
                if c.coefficients.is_some() || c.offset.is_some() {
                    return Err(err(
                        at,
                        "coefficients and offset belong to kind = \"linear\"; a \
                         half_rotation_coupling takes joints and gain"
                            .into(),
                    ));
                }
                let gain = c.gain.ok_or_else(|| {
                    err(
                        at.clone(),
                        "a half_rotation_coupling needs gain (1/2 for two identical joints in \
                         series)"
                            .into(),
                    )
                })?;
                HalfRotationCoupling::new(model, &joints, gain)
                    .and_then(|f| JointConstraint::new(model, &c.name, f))
                    .and_then(|jc| set.push(jc))
            }
            JointConstraintKind::Linear => {
                if c.gain.is_some() {
                    return Err(err(
                        at,
                        "gain belongs to kind = \"half_rotation_coupling\"; a linear coupling \
                         takes joints, coefficients and offset"
                            .into(),
                    ));
                }
                let coefficients = c.coefficients.as_deref().ok_or_else(|| {
                    err(
                        at.clone(),
                        "a linear coupling needs coefficients (one per joint)".into(),
                    )
                })?;
                let coordinates = joints
                    .iter()
                    .map(|j| model.coordinate_index(j))
                    .collect::<Result<Vec<_>>>()
                    .map_err(|e| err(at.clone(), e.to_string()))?;
                LinearCoupling::new(&coordinates, coefficients, c.offset.unwrap_or(0.0))
                    .and_then(|f| JointConstraint::new(model, &c.name, f))
                    .and_then(|jc| set.push(jc))
            }
        };
        pushed.map_err(|e| err(at, e.to_string()))?;
    }
    let independent = match &file.reduction {
        None => None,
        Some(r) => {
            let idx = r
                .independent
                .iter()
                .map(|j| model.coordinate_index(j))
                .collect::<Result<Vec<_>>>()
                .map_err(|e| err("reduction".into(), e.to_string()))?;
            Reduction::new(model, set.clone(), &idx)
                .map_err(|e| err("reduction".into(), e.to_string()))?;
            Some(idx)
        }
    };
    Ok((set, independent))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{inertia_matrix, Data};

    const TWO_LINK: &str = r#"
gravity = [0.0, 0.0, -9.81]

[[bodies]]
name = "link1"
joint = "q1"
type = "revolute"
axis = [0.0, 0.0, 1.0]
mass = 1.0
com = [0.25, 0.0, 0.0]
inertia = [0.02, 0.0, 0.0, 0.02, 0.0, 0.02]
damping = 0.1

[[bodies]]
name = "link2"
parent = "link1"
joint = "q2"
type = "revolute"
axis = [0.0, 0.0, 1.0]
xyz = [0.5, 0.0, 0.0]
mass = 2.0
com = [0.25, 0.0, 0.0]
inertia = [0.03, 0.0, 0.0, 0.03, 0.0, 0.03]

[[frames]]
name = "tip"
body = "link2"
xyz = [0.5, 0.0, 0.0]

[[point_weights]]
frame = "tip"
mass = 0.5
"#;

    fn build(text: &str) -> Result<Model> {
        model_from_toml_str(text, "test.toml", Path::new("."))
    }

    fn message_of(e: DynamicsError) -> String {
        e.to_string()
    }

    #[test]
    fn two_link_model_matches_the_builder() -> Result<()> {
        let model = build(TWO_LINK)?;
        assert_eq!(model.nq(), 2);
        assert_eq!(model.coordinate_names(), vec!["q1", "q2"]);
        assert_eq!(model.damping(), &[0.1, 0.0]);
        assert_eq!(model.point_weights().len(), 1);
        assert_eq!(model.point_weights()[0].mass, 0.5);
        let tip = model.frame_index("tip")?;
        assert_eq!(model.frames()[tip].body, Some(model.body_index("link2")?));

        // Planar 2-link arm: closed-form inertia matrix.
        let (m1, m2, l1, c1, c2, i1, i2) = (1.0, 2.0, 0.5, 0.25, 0.25, 0.02, 0.03);
        let mut data = Data::new(&model);
        let q2: f64 = 0.7;
        let m = inertia_matrix(&model, &mut data, &[0.3, q2])?;
        let m11 = i1 + i2 + m1 * c1 * c1 + m2 * (l1 * l1 + c2 * c2 + 2.0 * l1 * c2 * q2.cos());
        let m12 = i2 + m2 * (c2 * c2 + l1 * c2 * q2.cos());
        let m22 = i2 + m2 * c2 * c2;
        assert!((m[(0, 0)] - m11).abs() < 1e-12, "{m}");
        assert!((m[(0, 1)] - m12).abs() < 1e-12, "{m}");
        assert!((m[(1, 1)] - m22).abs() < 1e-12, "{m}");
        Ok(())
    }

    #[test]
    fn unknown_key_is_an_error_naming_key_file_and_line() {
        let text = TWO_LINK.replace("damping = 0.1", "dampnig = 0.1");
        let e = build(&text).unwrap_err();
        let line = text
            .lines()
            .position(|l| l.starts_with("dampnig"))
            .map(|i| i + 1)
            .unwrap();
        let msg = message_of(e);
        assert!(msg.contains("dampnig"), "{msg}");
        assert!(msg.contains("test.toml"), "{msg}");
        assert!(msg.contains(&format!("line {line}")), "{msg}");
        assert!(!msg.contains('\n'), "{msg}");

        let e = build("gravity = [0.0, 0.0, -9.81]\nfoo = 1\n").unwrap_err();
        let msg = message_of(e);
        assert!(msg.contains("foo") && msg.contains("line 2"), "{msg}");
    }

    #[test]
    fn bad_parent_is_an_error_naming_the_body_and_parent() {
        let text = TWO_LINK.replace("parent = \"link1\"", "parent = \"link7\"");
        let msg = message_of(build(&text).unwrap_err());
        assert!(msg.contains("test.toml"), "{msg}");
        assert!(msg.contains("bodies[1] 'link2'"), "{msg}");
        assert!(msg.contains("'link7'"), "{msg}");
    }

    #[test]
    fn revolute_without_axis_and_fixed_with_damping_are_errors() {
        let text = TWO_LINK.replacen("axis = [0.0, 0.0, 1.0]\n", "", 1);
        let msg = message_of(build(&text).unwrap_err());
        assert!(
            msg.contains("bodies[0] 'link1'") && msg.contains("axis"),
            "{msg}"
        );
        let text = TWO_LINK.replacen(
            "type = \"revolute\"\naxis = [0.0, 0.0, 1.0]",
            "type = \"fixed\"",
            1,
        );
        let msg = message_of(build(&text).unwrap_err());
        assert!(
            msg.contains("bodies[0] 'link1'") && msg.contains("damping"),
            "{msg}"
        );
    }

    #[test]
    fn inconsistent_inertia_is_rejected_unless_validation_is_off() -> Result<()> {
        let text = TWO_LINK.replace(
            "inertia = [0.02, 0.0, 0.0, 0.02, 0.0, 0.02]",
            "inertia = [0.02, 0.5, 0.0, 0.02, 0.0, 0.02]",
        );
        let msg = message_of(build(&text).unwrap_err());
        assert!(msg.contains("bodies[0] 'link1'"), "{msg}");
        let model = build(&format!("validate_inertia = false\n{text}"))?;
        assert_eq!(model.nbodies(), 2);
        Ok(())
    }

    #[test]
    fn inertia_about_com_and_about_origin_agree() -> Result<()> {
        // A 3D body: mass m, COM c, tensor about the COM I_c; about the origin
        // I_o = I_c + m (|c|^2 1 - c c^T).
        let (m, c) = (1.7, Vector3::new(0.1, -0.2, 0.3));
        let ic = Matrix3::new(0.05, 0.004, -0.003, 0.004, 0.06, 0.002, -0.003, 0.002, 0.07);
        let io = ic + (Matrix3::identity() * c.norm_squared() - c * c.transpose()) * m;
        let entry = |about: &str, i: &Matrix3<f64>| {
            format!(
                "[[bodies]]\nname = \"a\"\ntype = \"revolute\"\naxis = [0.0, 1.0, 0.0]\n\
                 [[bodies]]\nname = \"b\"\nparent = \"a\"\ntype = \"revolute\"\n\
                 axis = [1.0, 0.0, 0.0]\nxyz = [0.1, 0.4, 0.0]\nrpy = [0.2, -0.3, 0.5]\n\
                 mass = {m}\ncom = [{}, {}, {}]\ninertia = [{}, {}, {}, {}, {}, {}]\n\
                 inertia_about = \"{about}\"\n",
                c.x,
                c.y,
                c.z,
                i[(0, 0)],
                i[(0, 1)],
                i[(0, 2)],
                i[(1, 1)],
                i[(1, 2)],
                i[(2, 2)]
            )
        };
        // Body "a" is massless: allowed with validation on.
        let about_com = build(&entry("com", &ic))?;
        let about_origin = build(&entry("origin", &io))?;
        let (ia, ib) = (
            about_com.bodies()[1].inertia,
            about_origin.bodies()[1].inertia,
        );
        assert!((ia.rotational - ib.rotational).norm() < 1e-15);
        assert!((ia.first_moment - ib.first_moment).norm() < 1e-15);
        let q = [0.4, -1.1];
        let mut da = Data::new(&about_com);
        let mut db = Data::new(&about_origin);
        let ma = inertia_matrix(&about_com, &mut da, &q)?.clone();
        let mb = inertia_matrix(&about_origin, &mut db, &q)?;
        assert!((&ma - mb).norm() < 1e-14 * ma.norm(), "{ma} vs {mb}");
        assert!(ma[(1, 1)] > 0.0);
        Ok(())
    }

    #[test]
    fn urdf_base_with_overrides_and_appended_bodies() -> Result<()> {
        let dir = std::env::temp_dir().join(format!("iorac-model-file-{}", std::process::id()));
        std::fs::create_dir_all(&dir).map_err(|e| DynamicsError::ModelFile {
            location: dir.display().to_string(),
            message: e.to_string(),
        })?;
        let urdf = r#"<robot name="r">
  <link name="base"/>
  <link name="l1"><inertial><mass value="1"/><origin xyz="0.1 0 0"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/><dynamics damping="0.2"/></joint>
</robot>"#;
        std::fs::write(dir.join("r.urdf"), urdf).map_err(|e| DynamicsError::ModelFile {
            location: "r.urdf".into(),
            message: e.to_string(),
        })?;
        let toml = "urdf = \"r.urdf\"\ngravity = [0.0, 0.0, -1.0]\n\
            [[body_overrides]]\nname = \"l1\"\ngravity = false\ndamping = 0.5\n\
            [[bodies]]\nname = \"l2\"\nparent = \"l1\"\njoint = \"j2\"\ntype = \"revolute\"\n\
            axis = [0.0, 0.0, 1.0]\nxyz = [0.3, 0.0, 0.0]\nmass = 1.0\n\
            inertia = [0.01, 0.0, 0.0, 0.01, 0.0, 0.01]\n\
            [[bodies]]\nname = \"side\"\nparent = \"base\"\ntype = \"fixed\"\n";
        let path = dir.join("m.toml");
        std::fs::write(&path, toml).map_err(|e| DynamicsError::ModelFile {
            location: "m.toml".into(),
            message: e.to_string(),
        })?;
        let model = load_model_file(&path)?;
        assert_eq!(model.coordinate_names(), vec!["j1", "j2"]);
        assert_eq!(model.damping(), &[0.5, 0.0]);
        assert!(!model.bodies()[0].gravity_enabled);
        assert_eq!(model.gravity(), Vector3::new(0.0, 0.0, -1.0));
        assert_eq!(
            model.bodies()[2].parent,
            None,
            "URDF root link is the world"
        );
        assert!(model.frame_index("l1").is_ok());

        let bad = toml.replace("name = \"l1\"\ngravity", "name = \"lx\"\ngravity");
        let msg = message_of(model_from_toml_str(&bad, "m.toml", &dir).unwrap_err());
        assert!(msg.contains("body_overrides[0] 'lx'"), "{msg}");
        let _ = std::fs::remove_dir_all(&dir);
        Ok(())
    }
    #[test]
    fn prismatic_bodies_and_limits() -> Result<()> {
        let text = "[[bodies]]\nname = \"slider\"\njoint = \"s\"\ntype = \"prismatic\"\n\
            axis = [0.0, 0.0, 2.0]\nmass = 1.0\ninertia = [0.01, 0.0, 0.0, 0.01, 0.0, 0.01]\n\
            damping = 5.0\nlimit = { lower = 0.0, upper = 0.1, velocity = 0.05 }\n";
        let model = build(text)?;
        assert_eq!(
            model.coordinate_kind(0),
            Some(JointKind::Prismatic { axis: Vector3::z() })
        );
        let l = model.joint_limits()[0];
        assert_eq!((l.lower, l.upper, l.velocity), (0.0, 0.1, 0.05));
        assert_eq!(l.effort, f64::INFINITY);
        assert_eq!(model.damping(), &[5.0]);
        let bad = text.replace("upper = 0.1", "upper = -0.1");
        let msg = message_of(build(&bad).unwrap_err());
        assert!(
            msg.contains("bodies[0] 'slider'") && msg.contains("lower position limit"),
            "{msg}"
        );
        let bad = "[[bodies]]\nname = \"f\"\ntype = \"fixed\"\nlimit = { lower = 0.0 }\n";
        let msg = message_of(build(bad).unwrap_err());
        assert!(msg.contains("limit are only allowed"), "{msg}");
        Ok(())
    }

    #[test]
    fn urdf_fixed_links_merge_unless_kept_and_nominals_make_the_controller_model() -> Result<()> {
        let dir = std::env::temp_dir().join(format!("iorac-merge-{}", std::process::id()));
        let io = |e: std::io::Error| DynamicsError::ModelFile {
            location: "temp".into(),
            message: e.to_string(),
        };
        std::fs::create_dir_all(&dir).map_err(io)?;
        let urdf = r#"<robot name="r">
  <link name="base"/>
  <link name="arm"><inertial><mass value="2"/><origin xyz="0.2 0 0"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial></link>
  <link name="sensor"><inertial><mass value="0.3"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>
  <link name="tool0"/>
  <link name="load"/>
  <joint name="j" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="10" velocity="1"/></joint>
  <joint name="sensor_mount" type="fixed"><parent link="arm"/><child link="sensor"/>
    <origin xyz="0.4 0 0"/></joint>
  <joint name="tool_mount" type="fixed"><parent link="sensor"/><child link="tool0"/>
    <origin xyz="0.05 0 0"/></joint>
  <joint name="load_mount" type="fixed"><parent link="tool0"/><child link="load"/></joint>
</robot>"#;
        std::fs::write(dir.join("r.urdf"), urdf).map_err(io)?;
        let base = "urdf = \"r.urdf\"\n";
        // merged: one body; tool0 is a frame of arm, 0.45 m out
        let model = model_from_toml_str(base, "m.toml", &dir)?;
        assert_eq!(model.nbodies(), 1);
        let tool = model.frame_index("tool0")?;
        assert_eq!(model.frames()[tool].body, Some(0));
        assert!((model.frames()[tool].placement.translation.x - 0.45).abs() < 1e-15);
        assert!((model.bodies()[0].inertia.mass - 2.3).abs() < 1e-15);
        // keep_links, an uncertain body and a frame on a merged link
        let text = format!(
            "{base}keep_links = [\"sensor\"]\n[[frames]]\nname = \"grip\"\nbody = \"tool0\"\n\
             xyz = [0.0, 0.0, 0.1]\n[[uncertain]]\nkind = \"rigid_body\"\nname = \"u\"\n\
             body = \"load\"\nnominal = \"zero\"\n"
        );
        let model = model_from_toml_str(&text, "m.toml", &dir)?;
        let names: Vec<&str> = model.bodies().iter().map(|b| b.name.as_str()).collect();
        assert_eq!(names, ["arm", "sensor", "load"]);
        let grip = model.frame_index("grip")?;
        assert_eq!(
            model.frames()[grip].body,
            Some(1),
            "tool0 was merged into sensor"
        );
        let p = model.frames()[grip].placement.translation;
        assert!((p - Vector3::new(0.05, 0.0, 0.1)).norm() < 1e-15, "{p}");
        // merge off
        let off = model_from_toml_str(
            &format!("{base}merge_fixed_links = false\n"),
            "m.toml",
            &dir,
        )?;
        assert_eq!(off.nbodies(), 4);
        // nominals: zero, model, numbers
        let file = parse_model_file(&text, "m.toml")?;
        let ctrl = controller_model(&model, &file.uncertain, "m.toml")?;
        assert_eq!(ctrl.bodies()[2].inertia, SpatialInertia::zero());
        let sensor_uncertain = |nominal: &str| {
            format!(
                "{base}[[uncertain]]\nkind = \"rigid_body\"\nname = \"s\"\nbody = \"sensor\"\n\
                 nominal = {nominal}\n"
            )
        };
        let text = sensor_uncertain("\"model\"");
        let file = parse_model_file(&text, "m.toml")?;
        let model = build_model(&file, "m.toml", &dir)?;
        assert_eq!(controller_model(&model, &file.uncertain, "m.toml")?, model);
        let text = sensor_uncertain(
            "{ mass = 0.5, com = [0.0, 0.0, 0.1], inertia = [0.002, 0.0, 0.0, 0.002, 0.0, 0.001] }",
        );
        let file = parse_model_file(&text, "m.toml")?;
        let model = build_model(&file, "m.toml", &dir)?;
        let ctrl = controller_model(&model, &file.uncertain, "m.toml")?;
        let s = model.body_index("sensor")?;
        let expected = SpatialInertia::from_com(
            0.5,
            Vector3::new(0.0, 0.0, 0.1),
            Matrix3::from_diagonal(&Vector3::new(0.002, 0.002, 0.001)),
        );
        assert_eq!(ctrl.bodies()[s].inertia, expected);
        assert_eq!(
            ctrl.bodies()[0],
            model.bodies()[0],
            "other bodies unchanged"
        );
        // errors: an unknown nominal keyword names the line; keep_links of a missing link
        let text = sensor_uncertain("\"none\"");
        let msg = message_of(parse_model_file(&text, "m.toml").unwrap_err());
        assert!(
            msg.contains("m.toml, line") && msg.contains("nominal = \"none\" is unknown"),
            "{msg}"
        );
        let msg = message_of(
            model_from_toml_str(&format!("{base}keep_links = [\"nope\"]\n"), "m.toml", &dir)
                .unwrap_err(),
        );
        assert!(
            msg.contains("keep_links") && msg.contains("'nope'"),
            "{msg}"
        );
        let msg =
            message_of(model_from_toml_str("keep_links = [\"x\"]\n", "m.toml", &dir).unwrap_err());
        assert!(msg.contains("no urdf key"), "{msg}");
        let _ = std::fs::remove_dir_all(&dir);
        Ok(())
    }
}
