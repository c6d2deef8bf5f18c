//! The immutable multibody description (`Model`): kinematic tree of bodies on revolute,
//! prismatic and fixed joints, named frames, gravity-only point weights, joint damping and
//! limits, the links merged into bodies; its builder and the merging of fixed links.

use nalgebra::{Matrix3, Vector3};

use crate::constraints::quaternion_from_rotation;
use crate::error::{DynamicsError, Result};
use crate::input::number;
use crate::joint_motion::JointMotion;
use crate::spatial::{Pose, SpatialInertia};

/// The kind of joint between a body and its parent.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum JointKind {
    /// Rotation about a unit axis through the body frame origin, given in body (= joint)
    /// axes; one degree of freedom (rad). Positive angles are right-handed about the axis.
    Revolute {
        /// Unit axis in the body frame.
        axis: Vector3<f64>,
    },
    /// Translation along a unit axis given in body (= joint) axes; one degree of freedom
    /// (m). The body frame moves by `q axis` from its placement.
    Prismatic {
        /// Unit axis in the body frame.
        axis: Vector3<f64>,
    },
    /// No relative motion.
    Fixed,
}

impl JointKind {
    /// The axis of a moving joint, `None` for a fixed joint.
    pub fn axis(&self) -> Option<Vector3<f64>> {
        match self {
            JointKind::Revolute { axis } | JointKind::Prismatic { axis } => Some(*axis),
            JointKind::Fixed => None,
        }
    }
    /// Whether the joint has a coordinate.
    pub fn is_moving(&self) -> bool {
        !matches!(self, JointKind::Fixed)
    }
    /// `"revolute"`, `"prismatic"` or `"fixed"`.
    pub fn name(&self) -> &'static str {
        match self {
            JointKind::Revolute { .. } => "revolute",
            JointKind::Prismatic { .. } => "prismatic",
            JointKind::Fixed => "fixed",
        }
    }
}

/// Limits of one joint coordinate, kept for a safety layer (the dynamics never use them).
/// Units follow the joint: rad, rad/s, N m for revolute joints; m, m/s, N for prismatic
/// joints. An infinite value means no limit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimits {
    /// Lowest allowed coordinate (`-inf`: none).
    pub lower: f64,
    /// Highest allowed coordinate (`+inf`: none).
    pub upper: f64,
    /// Largest allowed `|qdot|` (`+inf`: none).
    pub velocity: f64,
    /// Largest allowed `|tau|` (`+inf`: none).
    pub effort: f64,
}

impl Default for JointLimits {
    fn default() -> Self {
        Self::unlimited()
    }
}

impl JointLimits {
    /// No limit at all.
    pub const fn unlimited() -> Self {
        Self {
            lower: f64::NEG_INFINITY,
            upper: f64::INFINITY,
            velocity: f64::INFINITY,
            effort: f64::INFINITY,
        }
    }

    /// Checks the limits of joint `joint`: no NaN, `lower <= upper`, velocity and effort
    /// limits `>= 0`.
    pub fn check(&self, joint: &str) -> Result<()> {
        let bad = |what: &str, value: f64, allowed: &'static str| DynamicsError::InvalidValue {
            what: format!("{what} limit of joint '{joint}'"),
            value,
            allowed,
        };
        for (what, value) in [
            ("lower position", self.lower),
            ("upper position", self.upper),
        ] {
            if value.is_nan() {
                return Err(bad(what, value, "a number (an infinity means no limit)"));
            }
        }
        if self.lower > self.upper {
            return Err(bad(
                "lower position",
                self.lower,
                "at most the upper position limit",
            ));
        }
        for (what, value) in [("velocity", self.velocity), ("effort", self.effort)] {
            if value.is_nan() || value < 0.0 {
                return Err(bad(what, value, "a number >= 0 (+inf means no limit)"));
            }
        }
        Ok(())
    }
}

/// A joint: its name, kind and, for a moving joint, its index in `q`.
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    /// Joint name (unique).
    pub name: String,
    /// Kind and axis.
    pub kind: JointKind,
    /// Index of the joint coordinate in `q`, `None` for a fixed joint.
    pub coordinate: Option<usize>,
}

/// A rigid body of the tree, attached to its parent by one joint.
///
/// The body frame is the joint frame: at `q = 0` it sits at `placement` in the parent
/// frame; a revolute joint rotates it about its axis through its origin,
/// `pose_in_parent(q) = placement * Rot(axis, q)`, a prismatic joint translates it,
/// `pose_in_parent(q) = placement * Trans(q axis)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Body {
    /// Body name (unique).
    pub name: String,
    /// Index of the parent body, `None` for a body attached to the world.
    pub parent: Option<usize>,
    /// The joint to the parent.
    pub joint: Joint,
    /// Placement of the joint frame in the parent body frame (at q = 0).
    pub placement: Pose,
    /// Spatial inertia about the body frame origin, body axes (including the links merged
    /// into the body, see [`Model::merged_links`]).
    pub inertia: SpatialInertia,
    /// Whether the body's own weight acts (at its centre of mass). When `false` the body
    /// still has inertia but no gravity; weight can then be placed with point weights.
    pub gravity_enabled: bool,
}

/// A named frame fixed on a body or in the world (sensor, tool, attachment point, load
/// point, a massless or merged link).
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// Frame name (unique among frames).
    pub name: String,
    /// Body the frame is fixed to; `None` for a frame fixed in the world (e.g. a link on a
    /// fixed joint to the root link, merged into the world).
    pub body: Option<usize>,
    /// Placement of the frame in the body frame (in the world frame for `body = None`).
    pub placement: Pose,
}

/// A gravity-only point mass fixed at the origin of a frame: it adds weight (generalized
/// gravity) but no inertia.
#[derive(Clone, Debug, PartialEq)]
pub struct PointWeight {
    /// Frame whose origin carries the weight.
    pub frame: usize,
    /// Mass (kg); may be negative (e.g. a load-tetrahedron vertex).
    pub mass: f64,
}

/// A link on a fixed joint that [`Model::merge_fixed_links`] folded into a body: it is a
/// frame of that body now, and its inertia is part of the body's.
#[derive(Clone, Debug, PartialEq)]
pub struct MergedLink {
    /// Link (former body) name; a frame of the same name marks it.
    pub name: String,
    /// Name of its fixed joint.
    pub joint_name: String,
    /// The body it was merged into; `None`: fixed in the world (its inertia never acts).
    pub body: Option<usize>,
    /// Placement of the link frame in the frame of `body` (of the world for `None`).
    pub placement: Pose,
    /// The link's own spatial inertia about its frame origin, in its axes.
    pub inertia: SpatialInertia,
}

/// Immutable description of a multibody tree. Build it with [`ModelBuilder`] or
/// [`crate::urdf::model_from_urdf_str`]; evaluate it with the free functions of this crate
/// on a [`crate::Data`] workspace.
#[derive(Clone, Debug)]
pub struct Model {
    pub(crate) bodies: Vec<Body>,
    pub(crate) frames: Vec<Frame>,
    pub(crate) point_weights: Vec<PointWeight>,
    pub(crate) gravity: Vector3<f64>,
    pub(crate) damping: Vec<f64>,
    /// Limits of each coordinate.
    pub(crate) limits: Vec<JointLimits>,
    /// Body index of each coordinate.
    pub(crate) coordinate_body: Vec<usize>,
    /// For each body, the chain of coordinates from the root to the body (indices into q),
    /// ordered root first; used by Jacobians.
    pub(crate) support: Vec<Vec<usize>>,
    /// Links on fixed joints folded into bodies.
    pub(crate) merged_links: Vec<MergedLink>,
    /// Derived from the above by [`Model::index`]: each body's joint motion subspace,
    /// specialised by axis.
    pub(crate) joint_motions: Vec<JointMotion>,
    /// Derived: the point weights of body `b` are
    /// `point_weight_order[point_weight_start[b]..point_weight_start[b + 1]]` (indices into
    /// `point_weights`, in their order).
    pub(crate) point_weight_start: Vec<usize>,
    /// Derived: point weight indices grouped by body (see `point_weight_start`).
    pub(crate) point_weight_order: Vec<usize>,
    /// Derived: the nearest coordinate supporting each coordinate (`None` at a root).
    pub(crate) coordinate_parent: Vec<Option<usize>>,
    /// Derived: whether each body has inertia (massless bodies are skipped).
    pub(crate) massive: Vec<bool>,
    /// Derived: whether each body is fixed to its parent with the identity placement (its
    /// twist, acceleration and gravity are its parent's; its wrench adds to the parent's
    /// unchanged), n_bodies.
    pub(crate) same_frame_as_parent: Vec<bool>,
    /// Derived: some body has gravity disabled or some point weight sits on a body.
    /// Inverse dynamics enters gravity as an acceleration `-g` of the base, which weighs
    /// every massive body and no point weight; such a model needs corrections to it.
    pub(crate) gravity_corrections: bool,
    /// Derived: the quaternion of each body's placement rotation (non-negative scalar part).
    pub(crate) body_quaternions: Vec<[f64; 4]>,
    /// Derived: the quaternion of each frame's placement rotation.
    pub(crate) frame_quaternions: Vec<[f64; 4]>,
    /// A number drawn from a process-wide counter whenever the body placements are set
    /// (built, merged, [`Model::set_body_placement`]): a [`crate::Data`] keeps the poses of
    /// its last configuration for one stamp (clones share it, having the same placements).
    pub(crate) kinematics_stamp: u64,
}

/// The next kinematics stamp (never 0, which marks a workspace without poses).
pub(crate) fn next_kinematics_stamp() -> u64 {
    static COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
    COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
}

/// Models are equal when their descriptions are (the derived fields follow from them; the
/// kinematics stamp is not part of the description).
impl PartialEq for Model {
    fn eq(&self, other: &Self) -> bool {
        self.bodies == other.bodies
            && self.frames == other.frames
            && self.point_weights == other.point_weights
            && self.gravity == other.gravity
            && self.damping == other.damping
            && self.limits == other.limits
            && self.coordinate_body == other.coordinate_body
            && self.support == other.support
            && self.merged_links == other.merged_links
    }
}

/// Whether `body` is fixed to a parent body with the identity placement.
fn same_frame_as_parent(body: &Body) -> bool {
    body.parent.is_some()
        && matches!(body.joint.kind, JointKind::Fixed)
        && body.placement.rotation == Matrix3::identity()
        && body.placement.translation == Vector3::zeros()
}

impl Model {
    /// Computes the derived fields (joint motion subspaces, point weights by body) from the
    /// bodies, frames and point weights; called by every constructor.
    fn index(mut self) -> Self {
        self.joint_motions = self
            .bodies
            .iter()
            .map(|b| JointMotion::of(&b.joint.kind))
            .collect();
        self.massive = self.bodies.iter().map(|b| !b.inertia.is_zero()).collect();
        self.same_frame_as_parent = self.bodies.iter().map(same_frame_as_parent).collect();
        self.kinematics_stamp = next_kinematics_stamp();
        self.body_quaternions = self
            .bodies
            .iter()
            .map(|b| quaternion_from_rotation(&b.placement.rotation))
            .collect();
        self.frame_quaternions = self
            .frames
            .iter()
            .map(|f| quaternion_from_rotation(&f.placement.rotation))
            .collect();
        let nb = self.bodies.len();
        let body_of = |pw: &PointWeight| self.frames[pw.frame].body;
        let mut start = vec![0; nb + 1];
        for pw in &self.point_weights {
            if let Some(b) = body_of(pw) {
                start[b + 1] += 1;
            }
        }
        for b in 0..nb {
            start[b + 1] += start[b];
        }
        let mut next = start.clone();
        let mut order = vec![0; start[nb]];
        for (k, pw) in self.point_weights.iter().enumerate() {
            if let Some(b) = body_of(pw) {
                order[next[b]] = k;
                next[b] += 1;
            }
        }
        self.point_weight_start = start;
        self.point_weight_order = order;
        // (massless bodies included: `with_body_inertia` may give them mass later)
        self.gravity_corrections =
            !self.point_weight_order.is_empty() || self.bodies.iter().any(|b| !b.gravity_enabled);
        self.coordinate_parent = self
            .coordinate_body
            .iter()
            .map(|&b| {
                let chain = &self.support[b];
                chain.len().checked_sub(2).map(|k| chain[k])
            })
            .collect();
        self
    }

    /// The point weights fixed on body `body` (indices into [`Model::point_weights`]).
    #[inline]
    pub(crate) fn point_weights_of(&self, body: usize) -> &[usize] {
        &self.point_weight_order[self.point_weight_start[body]..self.point_weight_start[body + 1]]
    }

    /// Number of joint coordinates (moving joints).
    pub fn nq(&self) -> usize {
        self.coordinate_body.len()
    }
    /// Number of bodies (world excluded).
    pub fn nbodies(&self) -> usize {
        self.bodies.len()
    }
    /// The bodies, in topological order (a parent before its children).
    pub fn bodies(&self) -> &[Body] {
        &self.bodies
    }
    /// The named frames.
    pub fn frames(&self) -> &[Frame] {
        &self.frames
    }
    /// The gravity-only point weights.
    pub fn point_weights(&self) -> &[PointWeight] {
        &self.point_weights
    }
    /// Gravity acceleration in world coordinates (m/s^2).
    pub fn gravity(&self) -> Vector3<f64> {
        self.gravity
    }
    /// Viscous damping coefficient of each coordinate (N m s/rad for revolute, N s/m for
    /// prismatic joints).
    pub fn damping(&self) -> &[f64] {
        &self.damping
    }
    /// Limits of each coordinate, in `q` order (kept for a safety layer; the dynamics do not
    /// use them).
    pub fn joint_limits(&self) -> &[JointLimits] {
        &self.limits
    }
    /// The kind (and axis) of the joint of coordinate `i`.
    pub fn coordinate_kind(&self, i: usize) -> Option<JointKind> {
        self.coordinate_body
            .get(i)
            .map(|&b| self.bodies[b].joint.kind)
    }
    /// The links on fixed joints folded into bodies ([`Model::merge_fixed_links`]), in tree
    /// order.
    pub fn merged_links(&self) -> &[MergedLink] {
        &self.merged_links
    }
    /// Coordinates that move frame `frame`, root first (empty for a frame fixed in the
    /// world or an unknown index).
    pub fn frame_support(&self, frame: usize) -> &[usize] {
        match self.frames.get(frame).and_then(|f| f.body) {
            Some(b) => self.support(b),
            None => &[],
        }
    }
    /// Body index of coordinate `i`.
    pub fn coordinate_body(&self, i: usize) -> Option<usize> {
        self.coordinate_body.get(i).copied()
    }
    /// Coordinates (indices into `q`) that move body `body`, root first.
    pub fn support(&self, body: usize) -> &[usize] {
        self.support.get(body).map(|v| v.as_slice()).unwrap_or(&[])
    }
    /// Name of the joint of each coordinate, in `q` order.
    pub fn coordinate_names(&self) -> Vec<String> {
        self.coordinate_body
            .iter()
            .map(|&b| self.bodies[b].joint.name.clone())
            .collect()
    }
    /// Index of the body called `name`.
    pub fn body_index(&self, name: &str) -> Result<usize> {
        self.bodies
            .iter()
            .position(|b| b.name == name)
            .ok_or_else(|| DynamicsError::UnknownName {
                kind: "body",
                name: name.to_string(),
            })
    }
    /// Index of the frame called `name`.
    pub fn frame_index(&self, name: &str) -> Result<usize> {
        self.frames
            .iter()
            .position(|f| f.name == name)
            .ok_or_else(|| DynamicsError::UnknownName {
                kind: "frame",
                name: name.to_string(),
            })
    }
    /// Index of the coordinate moved by the joint called `name`.
    pub fn coordinate_index(&self, joint: &str) -> Result<usize> {
        self.bodies
            .iter()
            .find(|b| b.joint.name == joint)
            .and_then(|b| b.joint.coordinate)
            .ok_or_else(|| DynamicsError::UnknownName {
                kind: "moving joint",
                name: joint.to_string(),
            })
    }
    /// Whether body `ancestor` is `body` or on its path to the world.
    pub fn is_ancestor(&self, ancestor: usize, body: usize) -> bool {
        let mut b = Some(body);
        while let Some(i) = b {
            if i == ancestor {
                return true;
            }
            b = self.bodies[i].parent;
        }
        false
    }
    /// Names of the regressor columns: `<body>.<parameter>` for the ten standard
    /// parameters of every body (see [`crate::spatial::PARAMETER_SUFFIXES`]).
    pub fn parameter_names(&self) -> Vec<String> {
        let mut names = Vec::with_capacity(self.bodies.len() * 10);
        for b in &self.bodies {
            for s in crate::spatial::PARAMETER_SUFFIXES {
                names.push(format!("{}.{}", b.name, s));
            }
        }
        names
    }
    /// Regressor columns of body `body` (ten standard parameters, see
    /// [`Model::parameter_names`]): select them to treat the body as unknown.
    pub fn body_parameter_columns(&self, body: usize) -> std::ops::Range<usize> {
        let k = crate::spatial::PARAMETERS_PER_BODY;
        body * k..(body + 1) * k
    }
    /// The stacked standard parameters of all bodies (the `pi` of `Y pi`).
    pub fn parameters(&self) -> Vec<f64> {
        self.bodies
            .iter()
            .flat_map(|b| b.inertia.parameters())
            .collect()
    }
    /// Moves the joint frame of body `body` to `placement` in its parent frame (identified
    /// kinematic parameters, e.g. a wrist centre estimated online). The tree's structure is
    /// unchanged, so every `Data` of the model stays valid; no allocation.
    pub fn set_body_placement(&mut self, body: usize, placement: Pose) -> Result<()> {
        check_placement(&placement, "body placement")?;
        let n = self.bodies.len();
        let b = self
            .bodies
            .get_mut(body)
            .ok_or(DynamicsError::DimensionMismatch {
                what: "body index",
                expected: n,
                got: body,
            })?;
        b.placement = placement;
        self.same_frame_as_parent[body] = same_frame_as_parent(b);
        self.body_quaternions[body] = quaternion_from_rotation(&placement.rotation);
        self.kinematics_stamp = next_kinematics_stamp();
        Ok(())
    }

    /// Moves frame `frame` to `placement` on its body; no allocation.
    pub fn set_frame_placement(&mut self, frame: usize, placement: Pose) -> Result<()> {
        check_placement(&placement, "frame placement")?;
        let n = self.frames.len();
        let f = self
            .frames
            .get_mut(frame)
            .ok_or(DynamicsError::DimensionMismatch {
                what: "frame index",
                expected: n,
                got: frame,
            })?;
        f.placement = placement;
        self.frame_quaternions[frame] = quaternion_from_rotation(&placement.rotation);
        Ok(())
    }

    /// Names of the per-link regressor columns of [`crate::link_regressor`]: the ten
    /// parameters of every body ([`Model::parameter_names`]), then those of every merged
    /// link ([`Model::merged_links`]), `<link>.<parameter>`.
    pub fn link_parameter_names(&self) -> Vec<String> {
        let mut names = self.parameter_names();
        for l in &self.merged_links {
            for s in crate::spatial::PARAMETER_SUFFIXES {
                names.push(format!("{}.{}", l.name, s));
            }
        }
        names
    }
    /// The per-link standard parameters, in the order of [`Model::link_parameter_names`]:
    /// each body's own part (its inertia minus those of the links merged into it, moved to
    /// its frame) and each merged link's own inertia about its frame origin, its axes.
    /// `link_regressor * link_parameters = regressor * parameters`.
    pub fn link_parameters(&self) -> Vec<f64> {
        let mut own: Vec<SpatialInertia> = self.bodies.iter().map(|b| b.inertia).collect();
        for l in &self.merged_links {
            if let Some(b) = l.body {
                let part = l.inertia.to_parent(&l.placement);
                own[b] = own[b] - part;
            }
        }
        own.iter()
            .chain(self.merged_links.iter().map(|l| &l.inertia))
            .flat_map(|i| i.parameters())
            .collect()
    }

    /// The model with every link on a fixed joint folded into the body it is fixed to
    /// (Featherstone, "Rigid Body Dynamics Algorithms", 2008, Sec. 4.1: a rigid assembly is
    /// one body): the link becomes a frame of that body (a link already has a frame of its
    /// name), its inertia is added to the body's, its children, frames and point weights
    /// move with it, and it is listed in [`Model::merged_links`]. Links fixed to the world
    /// become world frames (their inertia never acts). The coordinates and their order do
    /// not change; the bodies keep their order.
    ///
    /// A fixed link stays a body when its name is in `keep` (e.g. an uncertain body whose
    /// inertia a controller replaces, or a body whose placement is identified online), or
    /// when it has mass and its own weight switch differs from its parent's (merging would
    /// lose the switch). Every name in `keep` must be a body.
    pub fn merge_fixed_links(&self, keep: &[&str]) -> Result<Model> {
        for name in keep {
            self.body_index(name)
                .map_err(|_| DynamicsError::UnknownName {
                    kind: "body to keep unmerged",
                    name: name.to_string(),
                })?;
        }
        let nb = self.bodies.len();
        // Each old body's representative in the new model (a kept body, or the world) and the
        // placement of the old body frame in the representative's frame (`None`: identity).
        let mut target: Vec<Option<usize>> = vec![None; nb];
        let mut in_target: Vec<Option<Pose>> = vec![None; nb];
        let mut bodies: Vec<Body> = Vec::with_capacity(nb);
        let mut merged_links = Vec::new();
        // Links merged before (a model merged twice) move with their bodies.
        let relocate = |target: &[Option<usize>],
                        in_target: &[Option<Pose>],
                        body: Option<usize>,
                        placement: &Pose| match body {
            None => (None, *placement),
            Some(b) => (
                target[b],
                in_target[b].map_or(*placement, |p| p.compose(placement)),
            ),
        };
        for (i, body) in self.bodies.iter().enumerate() {
            let (parent, placement) = match body.parent {
                None => (None, body.placement),
                Some(p) => (
                    target[p],
                    in_target[p].map_or(body.placement, |x| x.compose(&body.placement)),
                ),
            };
            let parent_weight = parent.map(|p| bodies[p].gravity_enabled);
            let merge = body.joint.kind == JointKind::Fixed
                && !keep.contains(&body.name.as_str())
                && (body.inertia.is_zero()
                    || parent_weight.is_none_or(|w: bool| w == body.gravity_enabled));
            if merge {
                target[i] = parent;
                in_target[i] = Some(placement);
                if let Some(p) = parent {
                    if !body.inertia.is_zero() {
                        bodies[p].inertia += body.inertia.to_parent(&placement);
                    }
                }
                merged_links.push(MergedLink {
                    name: body.name.clone(),
                    joint_name: body.joint.name.clone(),
                    body: parent,
                    placement,
                    inertia: body.inertia,
                });
            } else {
                target[i] = Some(bodies.len());
                bodies.push(Body {
                    parent,
                    placement,
                    ..body.clone()
                });
            }
        }
        let mut previous: Vec<MergedLink> = self
            .merged_links
            .iter()
            .map(|l| {
                let (body, placement) = relocate(&target, &in_target, l.body, &l.placement);
                MergedLink {
                    body,
                    placement,
                    ..l.clone()
                }
            })
            .collect();
        previous.extend(merged_links);
        let frames = self
            .frames
            .iter()
            .map(|f| {
                let (body, placement) = relocate(&target, &in_target, f.body, &f.placement);
                Frame {
                    name: f.name.clone(),
                    body,
                    placement,
                }
            })
            .collect();
        let coordinate_body: Vec<usize> = self
            .coordinate_body
            .iter()
            .map(|&b| target[b].unwrap_or(0))
            .collect();
        let mut support: Vec<Vec<usize>> = Vec::with_capacity(bodies.len());
        for b in &bodies {
            let mut s = b.parent.map(|p| support[p].clone()).unwrap_or_default();
            if let Some(c) = b.joint.coordinate {
                s.push(c);
            }
            support.push(s);
        }
        Ok(Model {
            bodies,
            frames,
            point_weights: self.point_weights.clone(),
            gravity: self.gravity,
            damping: self.damping.clone(),
            limits: self.limits.clone(),
            coordinate_body,
            support,
            merged_links: previous,
            joint_motions: Vec::new(),
            point_weight_start: Vec::new(),
            point_weight_order: Vec::new(),
            coordinate_parent: Vec::new(),
            massive: Vec::new(),
            same_frame_as_parent: Vec::new(),
            gravity_corrections: false,
            body_quaternions: Vec::new(),
            frame_quaternions: Vec::new(),
            kinematics_stamp: 0,
        }
        .index())
    }

    /// A copy of the model with the inertia of body `body` replaced (the whole rigid body's:
    /// a body's inertia includes the links merged into it).
    pub fn with_body_inertia(&self, body: usize, inertia: SpatialInertia) -> Result<Model> {
        let mut m = self.clone();
        let n = m.bodies.len();
        let b = m
            .bodies
            .get_mut(body)
            .ok_or(DynamicsError::DimensionMismatch {
                what: "body index",
                expected: n,
                got: body,
            })?;
        check_inertia_magnitudes(&b.name, &inertia)?;
        b.inertia = inertia;
        m.massive[body] = !inertia.is_zero();
        Ok(m)
    }
}

/// Largest mass of a body or a point weight (kg): far above any robot, wearer or load (a
/// heavy industrial robot has a few tonnes); a larger value is a typing error, and its
/// products with lengths and rates overflow.
pub const MAX_MASS_KG: f64 = 1e6;

/// Most bodies of a model (links with a joint, fixed ones included before they are
/// merged): far above any robot or human model (a whole-body human has about 50); the
/// kernels' matrices grow with its square.
pub const MAX_BODIES: usize = 1000;

/// Largest distance in a model (m): joint and frame placements from their parent frame,
/// centres of mass from their body frame.
pub const MAX_LENGTH_M: f64 = 1e3;

/// Largest entry of a body's rotational inertia about its frame origin (kg m^2): a body of
/// [`MAX_MASS_KG`] at [`MAX_LENGTH_M`] from the origin.
pub const MAX_INERTIA_KGM2: f64 = MAX_MASS_KG * MAX_LENGTH_M * MAX_LENGTH_M;

/// The translation's coordinates, then the rotation's entries (column by column).
fn translation_then_rotation(placement: &Pose) -> [f64; 12] {
    let mut values = [0.0; 12];
    values[..3].copy_from_slice(placement.translation.as_slice());
    values[3..].copy_from_slice(placement.rotation.as_slice());
    values
}

/// Checks that a placement is finite with a proper rotation and coordinates at most
/// [`MAX_LENGTH_M`] in magnitude.
fn check_placement(placement: &Pose, what: &str) -> Result<()> {
    let r = &placement.rotation;
    // the first value that is not finite is shown as it is (inf stays inf); one pass
    // without a branch per entry (a placement is checked at every geometry update)
    let values = translation_then_rotation(placement);
    if let Some(index) = crate::error::first_non_finite(&values) {
        return Err(DynamicsError::InvalidValue {
            what: what.to_string(),
            value: values[index],
            allowed: "finite numbers",
        });
    }
    if (r.transpose() * r - Matrix3::identity()).norm() > 1e-9 || r.determinant() < 0.0 {
        return Err(DynamicsError::InvalidValue {
            what: format!("rotation of the {what}"),
            value: r.determinant(),
            allowed: "a proper rotation matrix (orthonormal, determinant +1)",
        });
    }
    let coordinate = placement.translation.amax();
    if coordinate > MAX_LENGTH_M {
        return Err(DynamicsError::InvalidValue {
            what: format!("largest coordinate of the {what} in its parent frame (m)"),
            value: coordinate,
            allowed: "at most 1e3 m in magnitude (lengths of a model are at most 1 km)",
        });
    }
    Ok(())
}

/// Checks that a spatial inertia has plausible magnitudes: finite values, |mass| at most
/// [`MAX_MASS_KG`], first-moment entries at most `MAX_MASS_KG * MAX_LENGTH_M` and
/// rotational-inertia entries at most [`MAX_INERTIA_KGM2`]. Applies to partial inertias too
/// (the known part of an uncertain body, whose mass may be small with a large first moment).
/// `body` names the body in the error.
pub fn check_inertia_magnitudes(body: &str, inertia: &SpatialInertia) -> Result<()> {
    let bad = |reason: String| DynamicsError::InvalidInertia {
        body: body.to_string(),
        reason,
    };
    if inertia.parameters().iter().any(|x| !x.is_finite()) {
        return Err(bad("inertial values must be finite".into()));
    }
    let mass = inertia.mass;
    if mass.abs() > MAX_MASS_KG {
        return Err(bad(format!(
            "mass {} kg is implausible; masses up to 1e6 kg are accepted",
            number(mass)
        )));
    }
    let moment = inertia.first_moment.amax();
    if moment > MAX_MASS_KG * MAX_LENGTH_M {
        return Err(bad(format!(
            "first moment (mass times centre of mass) entry {} kg m is implausible; entries \
             up to 1e9 kg m (1e6 kg at 1e3 m) are accepted",
            number(moment)
        )));
    }
    if let Some(x) = inertia
        .rotational
        .iter()
        .find(|x| x.abs() > MAX_INERTIA_KGM2)
    {
        return Err(bad(format!(
            "inertia entry {} kg m^2 is implausible; entries up to 1e12 kg m^2 (1e6 kg at \
             1e3 m) are accepted",
            number(*x)
        )));
    }
    Ok(())
}

/// Checks that a spatial inertia is physically consistent: either all-zero (a massless
/// frame), or a positive mass with a symmetric positive-semidefinite inertia tensor about
/// the centre of mass whose principal moments satisfy the triangle inequalities (each at
/// most the sum of the other two). Point masses (zero tensor) and thin rods (moments
/// `0, I, I`) are valid. `body` names the body in the error.
pub fn check_physical_inertia(body: &str, inertia: &SpatialInertia) -> Result<()> {
    let bad = |reason: String| DynamicsError::InvalidInertia {
        body: body.to_string(),
        reason,
    };
    let p = inertia.parameters();
    if p.iter().any(|x| !x.is_finite()) {
        return Err(bad("inertial values must be finite".into()));
    }
    if inertia.is_zero() {
        return Ok(());
    }
    if inertia.mass < 0.0 {
        return Err(bad(format!(
            "mass {} kg is not positive; a body needs mass > 0 (or all-zero inertial values \
             for a massless frame)",
            inertia.mass
        )));
    }
    if inertia.mass == 0.0 {
        return Err(bad(
            "mass 0 kg with a non-zero first moment or inertia tensor; a massless frame needs \
             all-zero inertial values, a body mass > 0"
                .into(),
        ));
    }
    let ic = inertia
        .inertia_about_com()
        .ok_or_else(|| bad("massless body".into()))?;
    let sym = (ic - ic.transpose()).norm();
    if sym > 1e-12 * (1.0 + ic.norm()) {
        return Err(bad("inertia tensor is not symmetric".into()));
    }
    let eig = nalgebra::SymmetricEigen::new(ic).eigenvalues;
    let (mut a, mut b, mut c) = (eig[0], eig[1], eig[2]);
    if a > b {
        std::mem::swap(&mut a, &mut b);
    }
    if b > c {
        std::mem::swap(&mut b, &mut c);
    }
    if a > b {
        std::mem::swap(&mut a, &mut b);
    }
    // Round-off of moving the tensor to the centre of mass scales with m |c|^2.
    let com = inertia.com().unwrap_or_default();
    let tol = 1e-12 * (c.abs() + inertia.mass * com.norm_squared());
    if a < -tol {
        return Err(bad(format!(
            "inertia tensor about the centre of mass is not positive definite, not even \
             semidefinite (principal moments {a:.6e}, {b:.6e}, {c:.6e}); a physical body has \
             all principal moments >= 0 (zero only for a point mass or a thin rod)"
        )));
    }
    if a + b < c - tol {
        return Err(bad(format!(
            "principal moments {a:.6e}, {b:.6e}, {c:.6e} violate the triangle inequality \
             (each must be at most the sum of the other two)"
        )));
    }
    Ok(())
}

/// Description of one body for [`ModelBuilder::add_body`].
#[derive(Clone, Debug, PartialEq)]
pub struct BodySpec {
    /// Body name (unique).
    pub name: String,
    /// Parent body name, `None` for the world.
    pub parent: Option<String>,
    /// Joint name (unique).
    pub joint_name: String,
    /// Joint kind (an axis need not be normalised; it is normalised here).
    pub joint: JointKind,
    /// Placement of the joint frame in the parent frame at q = 0.
    pub placement: Pose,
    /// Spatial inertia about the body frame origin, body axes.
    pub inertia: SpatialInertia,
    /// Whether the body's own weight acts.
    pub gravity_enabled: bool,
    /// Viscous damping of the joint (N m s/rad or N s/m; ignored for a fixed joint).
    pub damping: f64,
    /// Limits of the joint coordinate (ignored for a fixed joint).
    pub limits: JointLimits,
}

impl BodySpec {
    /// A revolute body with default settings (gravity on, no damping).
    pub fn revolute(
        name: &str,
        parent: Option<&str>,
        placement: Pose,
        axis: Vector3<f64>,
        inertia: SpatialInertia,
    ) -> Self {
        Self {
            name: name.to_string(),
            parent: parent.map(str::to_string),
            joint_name: format!("{name}_joint"),
            joint: JointKind::Revolute { axis },
            placement,
            inertia,
            gravity_enabled: true,
            damping: 0.0,
            limits: JointLimits::unlimited(),
        }
    }
    /// A prismatic body (translation along `axis`) with default settings (gravity on, no
    /// damping, no limits).
    pub fn prismatic(
        name: &str,
        parent: Option<&str>,
        placement: Pose,
        axis: Vector3<f64>,
        inertia: SpatialInertia,
    ) -> Self {
        Self {
            joint: JointKind::Prismatic { axis },
            ..Self::revolute(name, parent, placement, axis, inertia)
        }
    }
    /// A body rigidly fixed to its parent.
    pub fn fixed(
        name: &str,
        parent: Option<&str>,
        placement: Pose,
        inertia: SpatialInertia,
    ) -> Self {
        Self {
            joint: JointKind::Fixed,
            ..Self::revolute(name, parent, placement, Vector3::z(), inertia)
        }
    }
    /// Sets the joint name.
    pub fn with_joint_name(mut self, name: &str) -> Self {
        self.joint_name = name.to_string();
        self
    }
    /// Sets the joint damping.
    pub fn with_damping(mut self, damping: f64) -> Self {
        self.damping = damping;
        self
    }
    /// Switches the body's own weight on or off.
    pub fn with_gravity(mut self, enabled: bool) -> Self {
        self.gravity_enabled = enabled;
        self
    }
    /// Sets the joint limits.
    pub fn with_limits(mut self, limits: JointLimits) -> Self {
        self.limits = limits;
        self
    }
}

/// Builds a [`Model`] body by body (parents before children).
#[derive(Clone, Debug)]
pub struct ModelBuilder {
    model: Model,
    validate_inertia: bool,
}

impl Default for ModelBuilder {
    fn default() -> Self {
        Self::new()
    }
}

impl ModelBuilder {
    /// An empty model with gravity (0, 0, -9.81) m/s^2 and physical-inertia validation on.
    pub fn new() -> Self {
        Self {
            model: Model {
                bodies: Vec::new(),
                frames: Vec::new(),
                point_weights: Vec::new(),
                gravity: Vector3::new(0.0, 0.0, -9.81),
                damping: Vec::new(),
                limits: Vec::new(),
                coordinate_body: Vec::new(),
                support: Vec::new(),
                merged_links: Vec::new(),
                joint_motions: Vec::new(),
                point_weight_start: vec![0],
                point_weight_order: Vec::new(),
                coordinate_parent: Vec::new(),
                massive: Vec::new(),
                same_frame_as_parent: Vec::new(),
                gravity_corrections: false,
                body_quaternions: Vec::new(),
                frame_quaternions: Vec::new(),
                kinematics_stamp: 0,
            },
            validate_inertia: true,
        }
    }

    /// Whether [`ModelBuilder::add_body`] rejects physically inconsistent inertias
    /// ([`check_physical_inertia`], default `true`). Switch off to represent partial
    /// inertias, e.g. the known part of a link whose unknown part is adapted (such parts can
    /// be indefinite on their own). Massless bodies and point masses are always accepted.
    pub fn validate_inertia(mut self, on: bool) -> Self {
        self.validate_inertia = on;
        self
    }

    /// Sets gravity (world coordinates, m/s^2).
    pub fn gravity(mut self, gravity: Vector3<f64>) -> Self {
        self.model.gravity = gravity;
        self
    }

    /// Adds a body; returns its index.
    pub fn add_body(&mut self, spec: BodySpec) -> Result<usize> {
        let m = &mut self.model;
        if m.bodies.len() >= MAX_BODIES {
            return Err(DynamicsError::InvalidValue {
                what: format!(
                    "number of bodies (links with a joint, fixed ones included) at '{}'",
                    spec.name
                ),
                value: (m.bodies.len() + 1) as f64,
                allowed: "at most 1000 (M(q) alone has a million entries then)",
            });
        }
        if m.bodies.iter().any(|b| b.name == spec.name) {
            return Err(DynamicsError::DuplicateName {
                kind: "body",
                name: spec.name,
            });
        }
        if m.bodies.iter().any(|b| b.joint.name == spec.joint_name) {
            return Err(DynamicsError::DuplicateName {
                kind: "joint",
                name: spec.joint_name,
            });
        }
        let parent = match &spec.parent {
            None => None,
            Some(p) => Some(m.bodies.iter().position(|b| &b.name == p).ok_or_else(|| {
                DynamicsError::UnknownName {
                    kind: "parent body",
                    name: p.clone(),
                }
            })?),
        };
        check_placement(
            &spec.placement,
            &format!("placement of joint '{}'", spec.joint_name),
        )?;
        if !spec.damping.is_finite() || spec.damping < 0.0 {
            return Err(DynamicsError::InvalidValue {
                what: format!("damping of joint '{}'", spec.joint_name),
                value: spec.damping,
                allowed: "a finite number >= 0",
            });
        }
        check_inertia_magnitudes(&spec.name, &spec.inertia)?;
        if self.validate_inertia && spec.inertia != SpatialInertia::zero() {
            check_physical_inertia(&spec.name, &spec.inertia)?;
        }
        let joint = match spec.joint {
            JointKind::Revolute { axis } | JointKind::Prismatic { axis } => {
                let n = axis.norm();
                if !n.is_finite() || n < 1e-12 {
                    return Err(DynamicsError::InvalidAxis {
                        joint: spec.joint_name,
                        axis: [axis.x, axis.y, axis.z],
                    });
                }
                match spec.joint {
                    JointKind::Prismatic { .. } => JointKind::Prismatic { axis: axis / n },
                    _ => JointKind::Revolute { axis: axis / n },
                }
            }
            JointKind::Fixed => JointKind::Fixed,
        };
        if joint.is_moving() {
            spec.limits.check(&spec.joint_name)?;
        }
        let index = m.bodies.len();
        let coordinate = if joint.is_moving() {
            m.coordinate_body.push(index);
            m.damping.push(spec.damping);
            m.limits.push(spec.limits);
            Some(m.coordinate_body.len() - 1)
        } else {
            None
        };
        let mut support = parent.map(|p| m.support[p].clone()).unwrap_or_default();
        if let Some(c) = coordinate {
            support.push(c);
        }
        m.support.push(support);
        m.bodies.push(Body {
            name: spec.name,
            parent,
            joint: Joint {
                name: spec.joint_name,
                kind: joint,
                coordinate,
            },
            placement: spec.placement,
            inertia: spec.inertia,
            gravity_enabled: spec.gravity_enabled,
        });
        Ok(index)
    }

    /// Adds a named frame fixed on body `body`; returns its index.
    pub fn add_frame(&mut self, name: &str, body: &str, placement: Pose) -> Result<usize> {
        let b = self
            .model
            .bodies
            .iter()
            .position(|x| x.name == body)
            .ok_or_else(|| DynamicsError::UnknownName {
                kind: "body",
                name: body.to_string(),
            })?;
        self.push_frame(name, Some(b), placement)
    }

    /// Adds a named frame fixed in the world at `placement`; returns its index.
    pub fn add_world_frame(&mut self, name: &str, placement: Pose) -> Result<usize> {
        self.push_frame(name, None, placement)
    }

    fn push_frame(&mut self, name: &str, body: Option<usize>, placement: Pose) -> Result<usize> {
        let m = &mut self.model;
        if m.frames.iter().any(|f| f.name == name) {
            return Err(DynamicsError::DuplicateName {
                kind: "frame",
                name: name.to_string(),
            });
        }
        check_placement(&placement, "frame placement")?;
        m.frames.push(Frame {
            name: name.to_string(),
            body,
            placement,
        });
        Ok(m.frames.len() - 1)
    }

    /// Adds a gravity-only point weight of `mass` kg at the origin of frame `frame`.
    pub fn add_point_weight(&mut self, frame: &str, mass: f64) -> Result<usize> {
        if !(mass.is_finite() && mass.abs() <= MAX_MASS_KG) {
            return Err(DynamicsError::InvalidValue {
                what: format!("point weight at frame '{frame}' (kg)"),
                value: mass,
                allowed: "a finite mass of at most 1e6 kg in magnitude",
            });
        }
        let f = self.model.frame_index(frame)?;
        self.model
            .point_weights
            .push(PointWeight { frame: f, mass });
        Ok(self.model.point_weights.len() - 1)
    }

    /// Sets the limits of the moving joint named `joint`.
    pub fn set_limits(&mut self, joint: &str, limits: JointLimits) -> Result<()> {
        limits.check(joint)?;
        let c = self.model.coordinate_index(joint)?;
        self.model.limits[c] = limits;
        Ok(())
    }

    /// Sets the viscous damping of the joint named `joint`.
    pub fn set_damping(&mut self, joint: &str, damping: f64) -> Result<()> {
        if !damping.is_finite() || damping < 0.0 {
            return Err(DynamicsError::InvalidValue {
                what: format!("damping of joint '{joint}'"),
                value: damping,
                allowed: "a finite number >= 0",
            });
        }
        let c = self.model.coordinate_index(joint)?;
        self.model.damping[c] = damping;
        Ok(())
    }

    /// Index of a body already added.
    pub fn body_index(&self, name: &str) -> Result<usize> {
        self.model.body_index(name)
    }

    /// The model built so far.
    pub fn build(self) -> Model {
        self.model.index()
    }
}

#[cfg(test)]
mod placement_check_tests {
    use super::check_placement;
    use crate::error::DynamicsError;
    use crate::spatial::Pose;
    use nalgebra::Vector3;

    /// A placement with a value that is not finite is refused with that value, the first
    /// in the order translation, then rotation column by column; a finite proper one
    /// passes.
    #[test]
    fn a_placement_that_is_not_finite_is_refused_with_its_first_bad_value() {
        let good = Pose::from_translation(Vector3::new(0.1, -0.2, 0.3));
        assert!(check_placement(&good, "body placement").is_ok());
        for (at, bad) in [(0, f64::INFINITY), (2, f64::NAN), (7, f64::NEG_INFINITY)] {
            let mut placement = good;
            if at < 3 {
                placement.translation[at] = bad;
            } else {
                placement.rotation.as_mut_slice()[at - 3] = bad;
            }
            // a later bad value is not the one shown
            placement.rotation.as_mut_slice()[8] = f64::NAN;
            match check_placement(&placement, "body placement") {
                Err(DynamicsError::InvalidValue { what, value, .. }) => {
                    assert_eq!(what, "body placement");
                    assert_eq!(value.to_bits(), bad.to_bits(), "entry {at}");
                }
                other => panic!("entry {at}: {other:?}"),
            }
        }
    }
}
