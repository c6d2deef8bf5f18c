//! URDF import: builds a [`Model`] (kinematic tree, Eq. 1 inertial data, joint damping and
//! limits, one named frame per link) from a URDF document, with the `urdf-rs` parser.
//!
//! # Mapping
//!
//! * **Tree.** The root link is the one link that is no joint's child; it is the fixed
//!   world (its frame is the world frame, its `<inertial>`, if any, is ignored because it
//!   never moves). Every joint adds one body named after its child link, with the joint's
//!   name. Bodies are added depth first from the root, the children of a link in the order
//!   of their joints in the file, so a parent always precedes its children and `q` follows
//!   the file order of a serial chain.
//! * **Joints.** `revolute` and `continuous` become [`JointKind::Revolute`] about the
//!   `<axis>` (default `1 0 0`, normalised), `prismatic` becomes [`JointKind::Prismatic`]
//!   along it (q in m), `fixed` becomes [`JointKind::Fixed`]. `floating`, `planar`,
//!   `spherical` and `<mimic>` joints are errors naming the joint. `<dynamics damping>` is
//!   the joint's viscous damping (N m s/rad, or N s/m for a prismatic joint); `friction`,
//!   `<calibration>` and `<safety_controller>` are ignored.
//! * **Limits.** `<limit lower upper velocity effort>` of a moving joint is kept in the model
//!   ([`Model::joint_limits`], [`JointLimits`]) for a safety layer. Without `<limit>`, and
//!   for the position of a `continuous` joint, there is no limit (infinite); attributes the
//!   URDF version leaves out default as in urdf-rs (0 for `lower`, `upper` and `effort`
//!   before URDF 1.2, no limit from 1.2 on).
//! * **Frames.** A URDF link frame is its joint frame: the joint `<origin>` (xyz, and
//!   fixed-axis roll-pitch-yaw, `R = Rz(yaw) Ry(pitch) Rx(roll)`) places the child link
//!   frame in the parent link frame at `q = 0`. Every non-root link also becomes a named
//!   frame (same name). The root link has no frame: it is the world.
//! * **Inertia.** `<inertial>` gives the mass, the centre-of-mass frame (`<origin>` xyz,
//!   rpy in the link frame) and the inertia tensor `ixx..izz` about the centre of mass in
//!   that frame's axes; it is rotated to link axes (`R I R^T`) and moved to the link origin
//!   ([`SpatialInertia::from_com`]). A link without `<inertial>`, or with an all-zero one,
//!   is a massless frame (tool, sensor and intermediate frames of multi-axis joints). A
//!   positive mass with a positive-semidefinite tensor that satisfies the triangle
//!   inequality is a body, point masses (zero tensor) included
//!   ([`check_physical_inertia`]); any other inertia is an error naming the link, unless
//!   [`UrdfOptions::allow_nonphysical_inertia`] loads it anyway with a warning.
//! * **Fixed links are merged** ([`UrdfOptions::merge_fixed_links`], on by default): a link
//!   on a fixed joint becomes a frame of the body it is fixed to and its inertia is added to
//!   that body's ([`Model::merge_fixed_links`]), so the kernels walk one body per moving
//!   joint; links fixed to the root become world frames. [`UrdfOptions::keep_links`] keeps
//!   chosen links as bodies. The per-link regressor stays available
//!   ([`crate::link_regressor`]).
//! * **Gravity** is (0, 0, -9.81) m/s^2 in the root (world) frame; URDF has no gravity.
//!
//! Input is bounded: a file over [`MAX_URDF_BYTES`] or elements nested deeper than
//! [`MAX_XML_DEPTH`] are refused before parsing, and so are a document whose root element
//! is not `<robot>` and a robot of more than [`MAX_BODIES`] links besides the root. Masses, lengths and inertias are bounded as in the model builder
//! ([`MAX_MASS_KG`], [`MAX_LENGTH_M`], [`MAX_INERTIA_KGM2`]). Every problem is a
//! [`DynamicsError::Urdf`] whose `location` names the source and the element (with its
//! line) and whose one-line `message` says what is wrong and what is supported.

use std::collections::HashMap;
use std::path::Path;

use nalgebra::{Matrix3, Vector3};

use crate::error::{DynamicsError, Result};
use crate::input::{number, one_line};
pub use crate::input::{MAX_URDF_BYTES, MAX_XML_DEPTH};
use crate::model::{
    check_physical_inertia, BodySpec, JointKind, JointLimits, Model, ModelBuilder, MAX_BODIES,
    MAX_INERTIA_KGM2, MAX_LENGTH_M, MAX_MASS_KG,
};
use crate::spatial::{Pose, SpatialInertia};

/// The joint types the importer accepts, for error messages.
const SUPPORTED_JOINTS: &str = "supported joint types: revolute, continuous, prismatic, fixed";

/// How a URDF document becomes a [`Model`].
#[derive(Clone, Debug, PartialEq)]
pub struct UrdfOptions {
    /// Fold every link on a fixed joint into the body it is fixed to (default `true`).
    pub merge_fixed_links: bool,
    /// Links on fixed joints kept as bodies when merging (e.g. an uncertain body whose
    /// inertia a controller replaces); each must be a link of the document.
    pub keep_links: Vec<String>,
    /// Load inertias that are not physically consistent anyway, with one warning per link
    /// in [`UrdfModel::warnings`] (default `false`: they are errors). Many published
    /// descriptions carry such tensors.
    pub allow_nonphysical_inertia: bool,
}

impl Default for UrdfOptions {
    fn default() -> Self {
        Self {
            merge_fixed_links: true,
            keep_links: Vec::new(),
            allow_nonphysical_inertia: false,
        }
    }
}

/// A URDF document imported with [`load_urdf_file`] / [`load_urdf_str`].
#[derive(Clone, Debug, PartialEq)]
pub struct UrdfModel {
    /// The model.
    pub model: Model,
    /// Name of the root link (the world).
    pub root_link: String,
    /// One line per non-physical inertia loaded anyway, naming the link.
    pub warnings: Vec<String>,
}

/// Reads a URDF file and builds its [`Model`] with the default [`UrdfOptions`] (fixed
/// links merged, non-physical inertias refused; see the module documentation). Errors name
/// the file.
pub fn model_from_urdf_file(path: &Path) -> Result<Model> {
    Ok(load_urdf_file(path, &UrdfOptions::default())?.model)
}

/// Builds the [`Model`] of a URDF document given as text with the default [`UrdfOptions`];
/// `source` names the document in error messages (a file name, or e.g. `"<string>"`).
pub fn model_from_urdf_str(xml: &str, source: &str) -> Result<Model> {
    Ok(load_urdf_str(xml, source, &UrdfOptions::default())?.model)
}

/// Reads a URDF file (at most [`MAX_URDF_BYTES`]) and imports it with `options`.
pub fn load_urdf_file(path: &Path, options: &UrdfOptions) -> Result<UrdfModel> {
    let source = path.display().to_string();
    let xml = crate::input::read_text_file(path, MAX_URDF_BYTES).map_err(|message| {
        DynamicsError::Urdf {
            location: source.clone(),
            message,
        }
    })?;
    load_urdf_str(&xml, &source, options)
}

/// Imports a URDF document given as text with `options`; `source` names it in errors.
pub fn load_urdf_str(xml: &str, source: &str, options: &UrdfOptions) -> Result<UrdfModel> {
    if xml.len() as u64 > MAX_URDF_BYTES {
        return Err(DynamicsError::Urdf {
            location: source.to_string(),
            message: format!(
                "the document is larger than {MAX_URDF_BYTES} bytes, the most a URDF may have"
            ),
        });
    }
    let outline = Outline::scan(xml);
    if let Some((depth, line)) = outline.too_deep {
        return Err(DynamicsError::Urdf {
            location: source.to_string(),
            message: format!(
                "elements are nested more than {MAX_XML_DEPTH} levels deep (level {depth} at \
                 line {line}); a robot description nests a few levels, at most {MAX_XML_DEPTH} \
                 are accepted"
            ),
        });
    }
    // every link but the root becomes a body (fixed ones until they are merged): refuse a
    // robot over the builder's limit before the document is parsed and imported
    if let Some(link) = outline.links.get(MAX_BODIES + 1) {
        return Err(DynamicsError::Urdf {
            location: source.to_string(),
            message: format!(
                "the robot has {} links (link '{}', line {}, is one too many); at most {} \
                 links besides the root are accepted",
                outline.links.len(),
                link.name,
                link.line,
                MAX_BODIES
            ),
        });
    }
    if let Some((root, line)) = outline.root.as_ref().filter(|(name, _)| name != "robot") {
        return Err(DynamicsError::Urdf {
            location: source.to_string(),
            message: format!(
                "the root element is <{root}> (line {line}); a URDF document's root element \
                 is <robot>"
            ),
        });
    }
    let robot = match urdf_rs::read_from_string(xml) {
        Ok(robot) => robot,
        Err(e) => return Err(parse_error(&outline, source, &e.to_string())),
    };
    Importer {
        robot: &robot,
        outline: &outline,
        source,
        options,
    }
    .build()
}

/// The parse error of a document urdf-rs rejected; an unknown joint type is reported for
/// its joint, anything else with the parser's message.
fn parse_error(outline: &Outline, source: &str, parser_message: &str) -> DynamicsError {
    const URDF_TYPES: [&str; 7] = [
        "revolute",
        "continuous",
        "prismatic",
        "fixed",
        "floating",
        "planar",
        "spherical",
    ];
    for j in &outline.joints {
        if let Some(t) = &j.joint_type {
            if !URDF_TYPES.contains(&t.as_str()) {
                return DynamicsError::Urdf {
                    location: format!("{source}, joint '{}' (line {})", j.name, j.line),
                    message: format!("unknown joint type '{t}'; {SUPPORTED_JOINTS}"),
                };
            }
        }
    }
    let parser_message = one_line(parser_message);
    let parser_message = parser_message
        .strip_prefix("custom: ")
        .unwrap_or(&parser_message);
    let message = match &outline.nesting_error {
        Some(nesting) => format!("not a valid URDF document: {parser_message} ({nesting})"),
        None => format!("not a valid URDF document: {parser_message}"),
    };
    DynamicsError::Urdf {
        location: source.to_string(),
        message,
    }
}

/// Rotation of fixed-axis roll-pitch-yaw angles: `Rz(yaw) Ry(pitch) Rx(roll)`.
pub fn rotation_from_rpy(roll: f64, pitch: f64, yaw: f64) -> Matrix3<f64> {
    let (sr, cr) = roll.sin_cos();
    let (sp, cp) = pitch.sin_cos();
    let (sy, cy) = yaw.sin_cos();
    let rx = Matrix3::new(1.0, 0.0, 0.0, 0.0, cr, -sr, 0.0, sr, cr);
    let ry = Matrix3::new(cp, 0.0, sp, 0.0, 1.0, 0.0, -sp, 0.0, cp);
    let rz = Matrix3::new(cy, -sy, 0.0, sy, cy, 0.0, 0.0, 0.0, 1.0);
    rz * ry * rx
}

/// What the importer learns from the raw text that urdf-rs does not keep: line numbers,
/// whether a link has an `<inertial>` element (urdf-rs substitutes a zero one), and the
/// joint types as written.
#[derive(Debug, Default)]
struct Outline {
    links: Vec<LinkOutline>,
    joints: Vec<JointOutline>,
    /// The first badly nested or unclosed element, with its line.
    nesting_error: Option<String>,
    /// Depth and line of the first element nested deeper than [`MAX_XML_DEPTH`].
    too_deep: Option<(usize, usize)>,
    /// Name and line of the document's root element.
    root: Option<(String, usize)>,
}

#[derive(Debug)]
struct LinkOutline {
    name: String,
    line: usize,
    has_inertial: bool,
}

#[derive(Debug)]
struct JointOutline {
    name: String,
    line: usize,
    joint_type: Option<String>,
    has_limit: bool,
}

impl Outline {
    /// Scans the top-level `<link>` and `<joint>` elements of `<robot>`. Lenient: it never
    /// fails, and only refines messages of a document urdf-rs has parsed or rejected.
    fn scan(xml: &str) -> Outline {
        let bytes = xml.as_bytes();
        let mut out = Outline::default();
        // Open elements: name and line.
        let mut stack: Vec<(&str, usize)> = Vec::new();
        let mut i = 0;
        let mut line = 1;
        let mut counted = 0;
        while i < bytes.len() {
            if bytes[i] != b'<' {
                i += 1;
                continue;
            }
            let rest = &xml[i..];
            let skip_to = |pattern: &str| {
                rest.find(pattern)
                    .map_or(xml.len(), |k| i + k + pattern.len())
            };
            if rest.starts_with("<!--") {
                i = skip_to("-->");
                continue;
            }
            if rest.starts_with("<![CDATA[") {
                i = skip_to("]]>");
                continue;
            }
            if rest.starts_with("<?") {
                i = skip_to("?>");
                continue;
            }
            if rest.starts_with("<!") {
                i = skip_to(">");
                continue;
            }
            // An ordinary tag: find its '>' outside quoted attribute values.
            let mut end = i + 1;
            let mut quote = None;
            while end < bytes.len() {
                match (quote, bytes[end]) {
                    (None, b'"' | b'\'') => quote = Some(bytes[end]),
                    (Some(q), c) if c == q => quote = None,
                    (None, b'>') => break,
                    _ => {}
                }
                end += 1;
            }
            line += bytes[counted..i].iter().filter(|&&c| c == b'\n').count();
            counted = i;
            let tag = &xml[i + 1..end.min(xml.len())];
            i = end + 1;
            if let Some(closing) = tag.strip_prefix('/') {
                let closing = closing.trim();
                match stack.pop() {
                    Some((open, _)) if open == closing => {}
                    Some((open, open_line)) => {
                        out.nesting_error.get_or_insert_with(|| {
                            format!(
                                "</{closing}> at line {line} closes <{open}> of line {open_line}"
                            )
                        });
                    }
                    None => {
                        out.nesting_error.get_or_insert_with(|| {
                            format!("</{closing}> at line {line} closes no element")
                        });
                    }
                }
                continue;
            }
            let self_closing = tag.ends_with('/');
            let tag = tag.trim_end_matches('/');
            let name_end = tag.find(|c: char| c.is_whitespace()).unwrap_or(tag.len());
            let (name, attributes) = tag.split_at(name_end);
            if stack.is_empty() && out.root.is_none() {
                out.root = Some((name.to_string(), line));
            }
            let outer = stack.first().map(|e| e.0);
            let inner = stack.get(1).map(|e| e.0);
            match (stack.len(), outer, inner, name) {
                (1, Some("robot"), _, "link") => out.links.push(LinkOutline {
                    name: attribute(attributes, "name")
                        .unwrap_or_default()
                        .to_string(),
                    line,
                    has_inertial: false,
                }),
                (1, Some("robot"), _, "joint") => out.joints.push(JointOutline {
                    name: attribute(attributes, "name")
                        .unwrap_or_default()
                        .to_string(),
                    line,
                    joint_type: attribute(attributes, "type").map(str::to_string),
                    has_limit: false,
                }),
                (2, Some("robot"), Some("joint"), "limit") => {
                    if let Some(joint) = out.joints.last_mut() {
                        joint.has_limit = true;
                    }
                }
                (2, Some("robot"), Some("link"), "inertial") => {
                    if let Some(link) = out.links.last_mut() {
                        link.has_inertial = true;
                    }
                }
                _ => {}
            }
            if !self_closing {
                stack.push((name, line));
                if stack.len() > MAX_XML_DEPTH {
                    out.too_deep = Some((stack.len(), line));
                    return out;
                }
            }
        }
        if let Some((open, open_line)) = stack.last() {
            out.nesting_error
                .get_or_insert_with(|| format!("<{open}> of line {open_line} is never closed"));
        }
        out
    }

    fn link(&self, name: &str) -> Option<&LinkOutline> {
        self.links.iter().find(|l| l.name == name)
    }

    fn joint(&self, name: &str) -> Option<&JointOutline> {
        self.joints.iter().find(|j| j.name == name)
    }
}

/// The value of attribute `key` in the attribute text of a tag.
fn attribute<'a>(attributes: &'a str, key: &str) -> Option<&'a str> {
    let mut rest = attributes;
    loop {
        rest = rest.trim_start();
        let eq = rest.find('=')?;
        let name = rest[..eq].trim();
        let after = rest[eq + 1..].trim_start();
        let quote = after.chars().next()?;
        if quote != '"' && quote != '\'' {
            return None;
        }
        let close = after[1..].find(quote)?;
        if name == key {
            return Some(&after[1..1 + close]);
        }
        rest = &after[close + 2..];
    }
}

/// Builds the model of a parsed document.
struct Importer<'a> {
    robot: &'a urdf_rs::Robot,
    outline: &'a Outline,
    source: &'a str,
    options: &'a UrdfOptions,
}

impl Importer<'_> {
    fn link_location(&self, link: &str) -> String {
        match self.outline.link(link) {
            Some(l) => format!("{}, link '{link}' (line {})", self.source, l.line),
            None => format!("{}, link '{link}'", self.source),
        }
    }

    fn joint_location(&self, joint: &str) -> String {
        match self.outline.joint(joint) {
            Some(j) => format!("{}, joint '{joint}' (line {})", self.source, j.line),
            None => format!("{}, joint '{joint}'", self.source),
        }
    }

    fn error(location: String, message: String) -> DynamicsError {
        DynamicsError::Urdf { location, message }
    }

    fn build(&self) -> Result<UrdfModel> {
        let robot = self.robot;
        if robot.links.is_empty() {
            return Err(Self::error(
                self.source.to_string(),
                "the robot has no <link>; a URDF needs at least its root link".into(),
            ));
        }
        let mut link_index: HashMap<&str, usize> = HashMap::new();
        for (i, link) in robot.links.iter().enumerate() {
            if link_index.insert(link.name.as_str(), i).is_some() {
                return Err(Self::error(
                    self.link_location(&link.name),
                    "link name defined twice; link names must be unique".into(),
                ));
            }
        }
        // Parent joint of every link, and the joints leaving every link in file order.
        let mut parent_joint: Vec<Option<usize>> = vec![None; robot.links.len()];
        let mut child_joints: Vec<Vec<usize>> = vec![Vec::new(); robot.links.len()];
        let mut joint_names: HashMap<&str, usize> = HashMap::new();
        for (j, joint) in robot.joints.iter().enumerate() {
            if joint_names.insert(joint.name.as_str(), j).is_some() {
                return Err(Self::error(
                    self.joint_location(&joint.name),
                    "joint name defined twice; joint names must be unique".into(),
                ));
            }
            let lookup = |role: &str, link: &str| {
                link_index.get(link).copied().ok_or_else(|| {
                    Self::error(
                        self.joint_location(&joint.name),
                        format!("{role} link '{link}' is not defined by any <link>"),
                    )
                })
            };
            let parent = lookup("parent", &joint.parent.link)?;
            let child = lookup("child", &joint.child.link)?;
            if let Some(other) = parent_joint[child] {
                return Err(Self::error(
                    self.link_location(&joint.child.link),
                    format!(
                        "link is the child of joints '{}' and '{}'; a link of a tree has one parent joint",
                        robot.joints[other].name, joint.name
                    ),
                ));
            }
            parent_joint[child] = Some(j);
            child_joints[parent].push(j);
        }
        let roots: Vec<usize> = (0..robot.links.len())
            .filter(|&l| parent_joint[l].is_none())
            .collect();
        let root =
            match roots.as_slice() {
                [root] => *root,
                [] => return Err(Self::error(
                    self.source.to_string(),
                    "every link is the child of a joint (the joints form a loop); a tree needs \
                     exactly one root link that is no joint's child"
                        .into(),
                )),
                many => {
                    let names: Vec<String> = many
                        .iter()
                        .map(|&l| format!("'{}'", robot.links[l].name))
                        .collect();
                    return Err(Self::error(
                        self.source.to_string(),
                        format!(
                        "{} root links (links that are no joint's child): {}; a tree needs exactly \
                         one, connect the others with joints",
                        many.len(),
                        names.join(", ")
                    ),
                    ));
                }
            };
        // Depth-first order from the root, children in file order.
        let mut order: Vec<usize> = Vec::with_capacity(robot.joints.len());
        let mut pending: Vec<usize> = child_joints[root].iter().rev().copied().collect();
        while let Some(j) = pending.pop() {
            order.push(j);
            let child = link_index[robot.joints[j].child.link.as_str()];
            pending.extend(child_joints[child].iter().rev());
        }
        if order.len() != robot.joints.len() {
            let reached: Vec<bool> = {
                let mut r = vec![false; robot.joints.len()];
                for &j in &order {
                    r[j] = true;
                }
                r
            };
            let stray = robot
                .joints
                .iter()
                .enumerate()
                .find(|(j, _)| !reached[*j])
                .map(|(_, joint)| joint.name.as_str())
                .unwrap_or_default();
            return Err(Self::error(
                self.joint_location(stray),
                format!(
                    "joint is not connected to the root link '{}' (its links form a loop); a URDF \
                     must be a tree",
                    robot.links[root].name
                ),
            ));
        }

        let root_name = &robot.links[root].name;
        // Inertias are checked (or let through with a warning) link by link above.
        let mut builder = ModelBuilder::new().validate_inertia(false);
        let mut warnings = Vec::new();
        for &j in &order {
            let spec = self.body_spec(&robot.joints[j], root_name, &mut warnings)?;
            let link_name = spec.name.clone();
            let joint_name = spec.joint_name.clone();
            builder
                .add_body(spec)
                .map_err(|e| Self::error(self.joint_location(&joint_name), e.to_string()))?;
            builder
                .add_frame(&link_name, &link_name, Pose::identity())
                .map_err(|e| Self::error(self.link_location(&link_name), e.to_string()))?;
        }
        let model = builder.build();
        for name in &self.options.keep_links {
            if name == root_name {
                return Err(Self::error(
                    self.link_location(name),
                    format!(
                        "keep_links names the root link '{name}', which is the world; list \
                         links on fixed joints"
                    ),
                ));
            }
            if !link_index.contains_key(name.as_str()) {
                return Err(Self::error(
                    self.source.to_string(),
                    format!("keep_links names '{name}', which is not a link of the document"),
                ));
            }
        }
        let model = if self.options.merge_fixed_links {
            let keep: Vec<&str> = self.options.keep_links.iter().map(String::as_str).collect();
            model
                .merge_fixed_links(&keep)
                .map_err(|e| Self::error(self.source.to_string(), e.to_string()))?
        } else {
            model
        };
        Ok(UrdfModel {
            model,
            root_link: root_name.clone(),
            warnings,
        })
    }

    /// The body of the child link of `joint`.
    fn body_spec(
        &self,
        joint: &urdf_rs::Joint,
        root: &str,
        warnings: &mut Vec<String>,
    ) -> Result<BodySpec> {
        let at_joint = |message: String| Self::error(self.joint_location(&joint.name), message);
        let axis = || {
            let axis = Vector3::from(joint.axis.xyz.0);
            if !axis.iter().all(|x| x.is_finite()) || axis.norm() < 1e-12 {
                return Err(at_joint(format!(
                    "<axis xyz=\"{} {} {}\"> is invalid; the axis must be a finite non-zero vector",
                    axis.x, axis.y, axis.z
                )));
            }
            Ok(axis)
        };
        let kind = match joint.joint_type {
            urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                JointKind::Revolute { axis: axis()? }
            }
            urdf_rs::JointType::Prismatic => JointKind::Prismatic { axis: axis()? },
            urdf_rs::JointType::Fixed => JointKind::Fixed,
            ref other => {
                let name = match other {
                    urdf_rs::JointType::Floating => "floating",
                    urdf_rs::JointType::Planar => "planar",
                    urdf_rs::JointType::Spherical => "spherical",
                    _ => "unknown",
                };
                return Err(at_joint(format!(
                    "joint type '{name}' is not supported; {SUPPORTED_JOINTS}"
                )));
            }
        };
        if joint.mimic.is_some() {
            return Err(at_joint(
                "<mimic> joints are not supported; every moving joint must be an independent coordinate"
                    .into(),
            ));
        }
        let placement = pose(&joint.origin)
            .ok_or_else(|| at_joint("<origin> xyz and rpy must be finite numbers".into()))?;
        let damping = match (&kind, &joint.dynamics) {
            (JointKind::Revolute { .. } | JointKind::Prismatic { .. }, Some(d)) => {
                if !d.damping.is_finite() || d.damping < 0.0 {
                    return Err(at_joint(format!(
                        "<dynamics damping=\"{}\"> is invalid; damping must be a finite number >= 0 \
                         (N m s/rad, N s/m for a prismatic joint)",
                        d.damping
                    )));
                }
                d.damping
            }
            _ => 0.0,
        };
        let limits = self.joint_limits(joint)?;
        let link_name = joint.child.link.as_str();
        let link = self
            .robot
            .links
            .iter()
            .find(|l| l.name == link_name)
            .ok_or_else(|| at_joint(format!("child link '{link_name}' is not defined")))?;
        let inertia = self.link_inertia(link, warnings)?;
        let parent = (joint.parent.link != root).then_some(joint.parent.link.as_str());
        let mut spec = BodySpec::fixed(link_name, parent, placement, inertia)
            .with_joint_name(&joint.name)
            .with_damping(damping)
            .with_limits(limits);
        spec.joint = kind;
        Ok(spec)
    }

    /// The limits of a moving joint (see the module documentation).
    fn joint_limits(&self, joint: &urdf_rs::Joint) -> Result<JointLimits> {
        let has_limit = self.outline.joint(&joint.name).is_some_and(|j| j.has_limit);
        let mut limits = JointLimits::unlimited();
        if has_limit {
            let l = &joint.limit;
            limits.velocity = l.velocity;
            limits.effort = l.effort;
            if !matches!(joint.joint_type, urdf_rs::JointType::Continuous) {
                limits.lower = l.lower;
                limits.upper = l.upper;
            }
        }
        if matches!(joint.joint_type, urdf_rs::JointType::Fixed) {
            return Ok(JointLimits::unlimited());
        }
        limits.check(&joint.name).map_err(|e| {
            Self::error(
                format!("{} <limit>", self.joint_location(&joint.name)),
                match e {
                    DynamicsError::InvalidValue {
                        what,
                        value,
                        allowed,
                    } => {
                        format!("{what} = {value} is invalid; it must be {allowed}")
                    }
                    other => other.to_string(),
                },
            )
        })?;
        Ok(limits)
    }

    /// The spatial inertia of `link` about its origin in link axes (zero for a link without
    /// `<inertial>`).
    fn link_inertia(
        &self,
        link: &urdf_rs::Link,
        warnings: &mut Vec<String>,
    ) -> Result<SpatialInertia> {
        let inertial = &link.inertial;
        let i = &inertial.inertia;
        let all_zero = inertial.mass.value == 0.0
            && [i.ixx, i.ixy, i.ixz, i.iyy, i.iyz, i.izz]
                .iter()
                .all(|&x| x == 0.0);
        let present = self
            .outline
            .link(&link.name)
            .map_or(!all_zero, |l| l.has_inertial);
        if !present || all_zero {
            return Ok(SpatialInertia::zero());
        }
        let at_inertial = |message: String| {
            Self::error(
                format!("{} <inertial>", self.link_location(&link.name)),
                message,
            )
        };
        let com_frame = pose(&inertial.origin)
            .ok_or_else(|| at_inertial("<origin> xyz and rpy must be finite numbers".into()))?;
        let values = [
            inertial.mass.value,
            i.ixx,
            i.ixy,
            i.ixz,
            i.iyy,
            i.iyz,
            i.izz,
        ];
        if values.iter().any(|x| !x.is_finite()) {
            return Err(at_inertial(
                "mass and inertia values must be finite numbers".into(),
            ));
        }
        if inertial.mass.value.abs() > MAX_MASS_KG {
            return Err(at_inertial(format!(
                "<mass value=\"{}\"> is implausible; masses up to 1e6 kg are accepted",
                number(inertial.mass.value)
            )));
        }
        let coordinate = com_frame.translation.amax();
        if coordinate > MAX_LENGTH_M {
            return Err(at_inertial(format!(
                "<origin xyz> has a coordinate of {} m; lengths up to 1e3 m are accepted",
                number(coordinate)
            )));
        }
        if let Some(x) = values[1..].iter().find(|x| x.abs() > MAX_INERTIA_KGM2) {
            return Err(at_inertial(format!(
                "<inertia> entry {} kg m^2 is implausible; entries up to 1e12 kg m^2 are \
                 accepted",
                number(*x)
            )));
        }
        let tensor = Matrix3::new(
            i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
        );
        let r = com_frame.rotation;
        let inertia = SpatialInertia::from_com(
            inertial.mass.value,
            com_frame.translation,
            r * tensor * r.transpose(),
        );
        if let Err(e) = check_physical_inertia(&link.name, &inertia) {
            let reason = match e {
                DynamicsError::InvalidInertia { reason, .. } => reason,
                other => other.to_string(),
            };
            if !self.options.allow_nonphysical_inertia {
                return Err(at_inertial(format!(
                    "{reason} (to load it anyway with a warning: allow_nonphysical_inertia, \
                     --allow-nonphysical-inertia on the command line)"
                )));
            }
            warnings.push(format!(
                "URDF {} <inertial>: {reason}; loaded anyway (allow_nonphysical_inertia)",
                self.link_location(&link.name)
            ));
        }
        Ok(inertia)
    }
}

/// The placement of a URDF `<origin>`; `None` if a value is not finite.
fn pose(origin: &urdf_rs::Pose) -> Option<Pose> {
    let [x, y, z] = origin.xyz.0;
    let [roll, pitch, yaw] = origin.rpy.0;
    let values = [x, y, z, roll, pitch, yaw];
    values
        .iter()
        .all(|v| v.is_finite())
        .then(|| Pose::new(rotation_from_rpy(roll, pitch, yaw), Vector3::new(x, y, z)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rpy_is_fixed_axis_roll_then_pitch_then_yaw() {
        let half_pi = std::f64::consts::FRAC_PI_2;
        // yaw alone maps x to y
        let r = rotation_from_rpy(0.0, 0.0, half_pi);
        assert!((r * Vector3::x() - Vector3::y()).norm() < 1e-15);
        // roll then yaw: z -(roll pi/2 about x)-> -y -(yaw pi/2 about z)-> x
        let r = rotation_from_rpy(half_pi, 0.0, half_pi);
        assert!((r * Vector3::z() - Vector3::x()).norm() < 1e-15);
        // the other order (Rx Rz) would map z to -y
        let wrong = rotation_from_rpy(half_pi, 0.0, 0.0) * rotation_from_rpy(0.0, 0.0, half_pi);
        assert!((wrong * Vector3::z() + Vector3::y()).norm() < 1e-15);
        // pitch alone maps z to x (right-handed about y)
        let r = rotation_from_rpy(0.0, half_pi, 0.0);
        assert!((r * Vector3::z() - Vector3::x()).norm() < 1e-15);
    }

    #[test]
    fn outline_finds_links_inertials_and_lines() {
        let xml = "<?xml version=\"1.0\"?>\n<robot name='r'>\n<!-- <link name=\"ghost\"/> -->\n\
                   <link name=\"a\"><visual><inertial/></visual></link>\n\
                   <link name='b'>\n  <inertial><mass value='1'/></inertial>\n</link>\n\
                   <joint name=\"j\" type=\"screw\"><parent link=\"a\"/><child link=\"b\"/></joint>\n\
                   </robot>";
        let o = Outline::scan(xml);
        let names: Vec<&str> = o.links.iter().map(|l| l.name.as_str()).collect();
        assert_eq!(names, ["a", "b"]);
        assert!(
            !o.links[0].has_inertial,
            "an <inertial> inside <visual> does not count"
        );
        assert!(o.links[1].has_inertial);
        assert_eq!((o.links[0].line, o.links[1].line), (4, 5));
        assert_eq!(o.joints[0].joint_type.as_deref(), Some("screw"));
        assert_eq!(o.joints[0].line, 8);
    }

    #[test]
    fn outline_reports_the_first_nesting_error() {
        let o = Outline::scan("<robot>\n<link name='a'>\n<visual>\n</link>\n</robot>");
        assert_eq!(
            o.nesting_error.as_deref(),
            Some("</link> at line 4 closes <visual> of line 3")
        );
        let o = Outline::scan("<robot>\n<link name='a'>");
        assert_eq!(
            o.nesting_error.as_deref(),
            Some("<link> of line 2 is never closed")
        );
        let o = Outline::scan("<robot><link name='a'/></robot>\n</robot>");
        assert_eq!(
            o.nesting_error.as_deref(),
            Some("</robot> at line 2 closes no element")
        );
        assert!(Outline::scan("<robot><link name='a'/></robot>")
            .nesting_error
            .is_none());
    }

    #[test]
    fn attribute_reads_either_quote() {
        assert_eq!(attribute(" name = 'x' type=\"y\"", "type"), Some("y"));
        assert_eq!(attribute(" name = 'x' type=\"y\"", "name"), Some("x"));
        assert_eq!(attribute(" name='x'", "type"), None);
    }
}
