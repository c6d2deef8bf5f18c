//! The static 3D scene of a plant model, as the page builds it: the kinematic tree (one node
//! per body: its placement in the parent, then its joint), the named frames, the shapes of
//! the bodies, the centres of mass and point weights, and the loop closures.
//!
//! A body's shapes are its URDF `<visual>` elements (those of the links merged into it
//! included, at their frames) when the description has any; otherwise capsules from its
//! origin to each child joint origin, or, for a body without children, to its farthest
//! frame (tetrahedron vertices left out), or to twice its centre of mass; a body with none
//! of these is a small sphere. Capsule radii are a tenth of the body's longest capsule,
//! between 4 and 30 mm. Each such capsule ends in a *tip* node named after the child body
//! or frame it reaches, so the page's scene graph can be checked against the kinematics.

use std::any::Any;

use iorac_dynamics::{forward_kinematics, frame_pose, Data, FrameCoincidence, Model, Pose};
use nalgebra::{Rotation3, Vector3};
use serde::Serialize;

use crate::error::Result;
use crate::inertia_ellipsoid::quaternion_of;
use crate::visuals::{Geometry, Primitive, UrdfVisuals};

/// A placement as the page reads it: position and unit quaternion `(x, y, z, w)`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Placement {
    /// Origin of the child in the parent (m).
    pub position: [f64; 3],
    /// Rotation from child to parent axes.
    pub quaternion: [f64; 4],
}

impl From<&Pose> for Placement {
    fn from(p: &Pose) -> Self {
        Self {
            position: p.translation.into(),
            quaternion: quaternion_of(&p.rotation),
        }
    }
}

/// The joint of a body.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct JointNode {
    /// Joint name.
    pub name: String,
    /// `revolute`, `prismatic` or `fixed`.
    pub kind: &'static str,
    /// Unit axis in the body frame (moving joints).
    pub axis: Option<[f64; 3]>,
    /// Index in `q` (moving joints).
    pub coordinate: Option<usize>,
}

/// A body of the tree.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BodyNode {
    /// Body name.
    pub name: String,
    /// Parent body (`None`: the world).
    pub parent: Option<usize>,
    /// Placement of the joint frame in the parent frame at q = 0.
    pub placement: Placement,
    /// The joint.
    pub joint: JointNode,
    /// Radius of the body's capsules and joint markers (m).
    pub link_radius: f64,
}

/// A named frame.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FrameNode {
    /// Frame name.
    pub name: String,
    /// Body (`None`: the world).
    pub body: Option<usize>,
    /// Placement in the body frame.
    pub placement: Placement,
}

/// The geometry of a shape: a primitive (URDF conventions), or a mesh of the scene.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum ShapeGeometry {
    /// A box, cylinder, capsule or sphere.
    Primitive(Primitive),
    /// A mesh.
    Mesh(MeshShape),
}

/// Mesh `mesh` of the scene's mesh list, scaled per axis (`kind` is `"mesh"`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MeshShape {
    /// `"mesh"`.
    pub kind: &'static str,
    /// Index in the mesh list.
    pub mesh: usize,
    /// Scale per axis.
    pub scale: [f64; 3],
}

/// Where a shape comes from.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "from", rename_all = "snake_case")]
pub enum ShapeSource {
    /// Visual `index` of URDF link `link`.
    Visual {
        /// Link name.
        link: String,
        /// Index among the link's visuals.
        index: usize,
    },
    /// Made from the model (module documentation).
    Generated,
}

/// The end of a generated capsule, at the origin of a child body or of a frame.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Tip {
    /// The child body or frame the capsule reaches.
    pub target: String,
    /// The point in the body frame.
    pub point: [f64; 3],
}

/// A shape fixed on a body.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Shape {
    /// Body (`None`: the world).
    pub body: Option<usize>,
    /// Placement of the geometry in the body frame.
    pub origin: Placement,
    /// Geometry.
    pub geometry: ShapeGeometry,
    /// RGBA colour (URDF material), if any.
    pub color: Option<[f64; 4]>,
    /// Origin of the shape.
    pub source: ShapeSource,
    /// The capsule's end (generated capsules reaching a named body or frame).
    pub tip: Option<Tip>,
}

/// A mesh of the scene.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneMesh {
    /// The file name as the URDF writes it.
    pub filename: String,
    /// Vertex positions.
    pub positions: Vec<f32>,
    /// Triangle indices.
    pub indices: Vec<u32>,
}

/// A body's centre of mass.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CentreOfMass {
    /// Body.
    pub body: usize,
    /// Mass (kg).
    pub mass: f64,
    /// Centre of mass in the body frame (m).
    pub point: [f64; 3],
}

/// A gravity-only point weight.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PointWeightNode {
    /// Frame at whose origin it acts.
    pub frame: usize,
    /// Mass (kg).
    pub mass: f64,
}

/// A loop closure drawn as the segment between its two frames.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ClosureNode {
    /// Constraint name.
    pub name: String,
    /// The frames that coincide (`None` for a joint-space constraint, which has no geometry).
    pub frames: Option<[usize; 2]>,
    /// `full`, `position`, `orientation`, `planar_position` or `joint_space`.
    pub kind: String,
}

/// The static scene of a plant.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// Bodies, parents first.
    pub bodies: Vec<BodyNode>,
    /// Frames.
    pub frames: Vec<FrameNode>,
    /// Shapes.
    pub shapes: Vec<Shape>,
    /// Meshes the shapes refer to.
    pub meshes: Vec<SceneMesh>,
    /// Centres of mass of the bodies with mass.
    pub centres_of_mass: Vec<CentreOfMass>,
    /// Point weights.
    pub point_weights: Vec<PointWeightNode>,
    /// Loop closures.
    pub closures: Vec<ClosureNode>,
    /// The world's up direction (against gravity; z without gravity).
    pub up: [f64; 3],
    /// A length that sizes markers: the largest distance of a body or frame origin from
    /// their centroid at `q0` (at least 5 cm).
    pub scale: f64,
    /// What could not be shown, one line each.
    pub notes: Vec<String>,
}

fn joint_node(model: &Model, b: usize) -> JointNode {
    let joint = &model.bodies()[b].joint;
    JointNode {
        name: joint.name.clone(),
        kind: joint.kind.name(),
        axis: joint.kind.axis().map(Into::into),
        coordinate: joint.coordinate,
    }
}

/// A placement whose z axis points along `direction` (any such rotation), at `position`.
fn along(position: Vector3<f64>, direction: &Vector3<f64>) -> Pose {
    let rotation = Rotation3::rotation_between(&Vector3::z(), direction).unwrap_or_else(|| {
        // Opposite to z: half a turn about x.
        Rotation3::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
    });
    Pose::new(*rotation.matrix(), position)
}

/// The scene of `model` at initial coordinates `q0`; `visuals` are the URDF's visuals (if
/// the description has a URDF); `vertex_frames` names the tetrahedron vertex frames (left
/// out of capsule ends); `closures` the plant's constraints.
pub fn scene_of(
    model: &Model,
    q0: &[f64],
    visuals: Option<&UrdfVisuals>,
    vertex_frames: &[String],
    closures: Option<&iorac_dynamics::ConstraintSet>,
) -> Result<Scene> {
    let mut notes = Vec::new();
    let bodies_of_model = model.bodies();
    let frames_of_model = model.frames();
    let mut shapes = Vec::new();
    let mut meshes = Vec::new();
    let mut has_visual = vec![false; bodies_of_model.len()];
    if let Some(v) = visuals {
        for visual in &v.visuals {
            let anchor = match model.frame_index(&visual.link) {
                Ok(f) => Some((frames_of_model[f].body, frames_of_model[f].placement)),
                Err(_) if v.root_link.as_deref() == Some(visual.link.as_str()) => {
                    Some((None, Pose::identity()))
                }
                Err(_) => None,
            };
            let Some((body, link_pose)) = anchor else {
                notes.push(format!(
                    "the visuals of link '{}' are not shown: the model has no frame of that name",
                    visual.link
                ));
                continue;
            };
            if let Some(b) = body {
                has_visual[b] = true;
            }
            let geometry = match &visual.geometry {
                Geometry::Primitive(p) => ShapeGeometry::Primitive(*p),
                Geometry::Mesh {
                    filename,
                    mesh,
                    scale,
                    ..
                } => {
                    meshes.push(SceneMesh {
                        filename: filename.clone(),
                        positions: mesh.positions.clone(),
                        indices: mesh.indices.clone(),
                    });
                    ShapeGeometry::Mesh(MeshShape {
                        kind: "mesh",
                        mesh: meshes.len() - 1,
                        scale: *scale,
                    })
                }
            };
            shapes.push(Shape {
                body,
                origin: Placement::from(&link_pose.compose(&visual.origin)),
                geometry,
                color: visual.color,
                source: ShapeSource::Visual {
                    link: visual.link.clone(),
                    index: visual.index,
                },
                tip: None,
            });
        }
    }
    let mut link_radius = vec![0.0; bodies_of_model.len()];
    for (b, body) in bodies_of_model.iter().enumerate() {
        let mut ends: Vec<(Vector3<f64>, Option<String>)> = bodies_of_model
            .iter()
            .filter(|c| c.parent == Some(b))
            .map(|c| (c.placement.translation, Some(c.name.clone())))
            .filter(|(p, _)| p.norm() > 1e-9)
            .collect();
        if ends.is_empty() {
            let farthest = frames_of_model
                .iter()
                .filter(|f| f.body == Some(b) && !vertex_frames.contains(&f.name))
                .map(|f| (f.placement.translation, f.name.clone()))
                .filter(|(p, _)| p.norm() > 1e-9)
                .max_by(|x, y| x.0.norm().total_cmp(&y.0.norm()));
            if let Some((p, name)) = farthest {
                ends.push((p, Some(name)));
            } else if let Some(c) = body.inertia.com().filter(|c| c.norm() > 1e-9) {
                ends.push((c * 2.0, None));
            }
        }
        let longest = ends.iter().map(|(p, _)| p.norm()).fold(0.0, f64::max);
        let radius = (longest / 10.0).clamp(0.004, 0.03);
        link_radius[b] = radius;
        if has_visual[b] {
            continue;
        }
        if ends.is_empty() {
            shapes.push(Shape {
                body: Some(b),
                origin: Placement::from(&Pose::identity()),
                geometry: ShapeGeometry::Primitive(Primitive::Sphere { radius: 0.02 }),
                color: None,
                source: ShapeSource::Generated,
                tip: None,
            });
        }
        for (end, target) in ends {
            let length = end.norm();
            shapes.push(Shape {
                body: Some(b),
                origin: Placement::from(&along(end * 0.5, &end)),
                geometry: ShapeGeometry::Primitive(Primitive::Capsule { radius, length }),
                color: None,
                source: ShapeSource::Generated,
                tip: target.map(|target| Tip {
                    target,
                    point: end.into(),
                }),
            });
        }
    }
    let bodies = bodies_of_model
        .iter()
        .enumerate()
        .map(|(b, body)| BodyNode {
            name: body.name.clone(),
            parent: body.parent,
            placement: Placement::from(&body.placement),
            joint: joint_node(model, b),
            link_radius: link_radius[b],
        })
        .collect();
    let frames = frames_of_model
        .iter()
        .map(|f| FrameNode {
            name: f.name.clone(),
            body: f.body,
            placement: Placement::from(&f.placement),
        })
        .collect();
    let centres_of_mass = bodies_of_model
        .iter()
        .enumerate()
        .filter_map(|(b, body)| {
            let com = body.inertia.com()?;
            (body.inertia.mass > 0.0).then(|| CentreOfMass {
                body: b,
                mass: body.inertia.mass,
                point: com.into(),
            })
        })
        .collect();
    let point_weights = model
        .point_weights()
        .iter()
        .map(|w| PointWeightNode {
            frame: w.frame,
            mass: w.mass,
        })
        .collect();
    let closures = closures
        .map(|set| {
            set.constraints()
                .map(|c| {
                    let any: &dyn Any = c;
                    match any.downcast_ref::<FrameCoincidence>() {
                        Some(fc) => {
                            let (a, b) = fc.frames();
                            ClosureNode {
                                name: c.name().to_string(),
                                frames: Some([a, b]),
                                kind: coincidence_name(fc.kind()).to_string(),
                            }
                        }
                        None => ClosureNode {
                            name: c.name().to_string(),
                            frames: None,
                            kind: "joint_space".into(),
                        },
                    }
                })
                .collect()
        })
        .unwrap_or_default();
    let gravity = model.gravity();
    let up = if gravity.norm() > 0.0 {
        (-gravity / gravity.norm()).into()
    } else {
        [0.0, 0.0, 1.0]
    };
    Ok(Scene {
        bodies,
        frames,
        shapes,
        meshes,
        centres_of_mass,
        point_weights,
        closures,
        up,
        scale: characteristic_length(model, q0)?,
        notes,
    })
}

fn coincidence_name(kind: iorac_dynamics::Coincidence) -> &'static str {
    match kind {
        iorac_dynamics::Coincidence::Full => "full",
        iorac_dynamics::Coincidence::Position => "position",
        iorac_dynamics::Coincidence::Orientation => "orientation",
        iorac_dynamics::Coincidence::PlanarPosition => "planar_position",
    }
}

/// The largest distance of a body or frame origin from their centroid at `q0`, at least
/// 5 cm.
fn characteristic_length(model: &Model, q0: &[f64]) -> Result<f64> {
    let mut data = Data::new(model);
    forward_kinematics(model, &mut data, q0)?;
    let mut points: Vec<Vector3<f64>> = (0..model.nbodies())
        .filter_map(|b| data.body_pose(b).map(|p| p.translation))
        .collect();
    for f in 0..model.frames().len() {
        points.push(frame_pose(model, &data, f)?.translation);
    }
    if points.is_empty() {
        return Ok(0.05);
    }
    let centroid = points.iter().sum::<Vector3<f64>>() / points.len() as f64;
    let spread = points
        .iter()
        .map(|p| (p - centroid).norm())
        .fold(0.0, f64::max);
    Ok(spread.max(0.05))
}
