//! What the controller believes about each uncertain body (paper Eq. 3), from a parameter
//! vector of its block: the mass, the centre of mass and the equivalent ellipsoid of inertia
//! ([`crate::inertia_ellipsoid`]), in the block body's frame.
//!
//! * Paper body (`[m, phi_xx, phi_yy, phi_zz, c1, c2, c3]`, Eqs. 20-21) and its full-inertia
//!   form: the load's mass `m`; its centre of mass `sum_j c_j x_j / m` over the four
//!   tetrahedron vertices `x_j` (`c4 = m - c1 - c2 - c3`), where its weight acts; the inertia
//!   `diag(phi)` (or the full tensor) with the mass at the body frame origin, where the
//!   block puts it for `M` and `C`, so the ellipsoid is centred there.
//! * Rigid body (ten standard parameters): the whole body, the controller model's known
//!   part plus the block's parameters (an offset from it, or all of it for
//!   `nominal = "zero"`); the ellipsoid of its inertia about its centre of mass.
//!
//! Joint-damping and BMFLC blocks have no body and are not drawn.

use iorac_control::ParameterBlock;
use iorac_dynamics::{
    forward_kinematics, frame_pose, Data, JointKind, Model, Pose, SpatialInertia,
};
use nalgebra::{Matrix3, Vector3};

use crate::error::Result;
use crate::inertia_ellipsoid::Ellipsoid;

/// The body of an uncertain block and how to read its parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct BlockBody {
    /// Block name.
    pub name: String,
    /// `paper_body`, `paper_body_full` or `rigid_body`.
    pub kind: &'static str,
    /// Index of the block's first parameter in `p`.
    pub offset: usize,
    /// Number of parameters.
    pub len: usize,
    /// The plant body the block's body is drawn on (`None`: the world).
    pub plant_body: Option<usize>,
    /// Placement of the block's body frame in that plant body's frame.
    pub in_plant_body: Pose,
    /// Tetrahedron vertices in the block's body frame (paper bodies).
    pub vertices: Option<[Vector3<f64>; 4]>,
    /// Vertex frame names (paper bodies).
    pub vertex_frames: Option<[String; 4]>,
    /// The controller model's known inertia of the body (added for rigid-body blocks).
    pub known: SpatialInertia,
}

/// One belief (or the truth) of a block.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Belief {
    /// Mass (kg).
    pub mass: f64,
    /// Centre of mass in the block's body frame (`None` for a zero mass).
    pub com: Option<Vector3<f64>>,
    /// Equivalent ellipsoid of inertia, block body frame (`None` if not finite).
    pub ellipsoid: Option<Ellipsoid>,
    /// Tetrahedron vertex masses `c1..c4` (paper bodies).
    pub vertex_masses: Option<[f64; 4]>,
}

/// Number of numbers per belief in [`Belief::to_row`].
pub const BELIEF_ROW: usize = 19;

/// Names of the numbers of [`Belief::to_row`], in order.
pub const BELIEF_ROW_NAMES: [&str; BELIEF_ROW] = [
    "mass",
    "com_x",
    "com_y",
    "com_z",
    "centre_x",
    "centre_y",
    "centre_z",
    "axes_qx",
    "axes_qy",
    "axes_qz",
    "axes_qw",
    "semi_axis_1",
    "semi_axis_2",
    "semi_axis_3",
    "physical",
    "c1",
    "c2",
    "c3",
    "c4",
];

impl Belief {
    /// The numbers of [`BELIEF_ROW_NAMES`], NaN where a quantity is missing; `physical` is 1
    /// or 0.
    pub fn to_row(&self) -> [f64; BELIEF_ROW] {
        let mut row = [f64::NAN; BELIEF_ROW];
        row[0] = self.mass;
        if let Some(c) = self.com {
            row[1..4].copy_from_slice(c.as_slice());
        }
        if let Some(e) = &self.ellipsoid {
            row[4..7].copy_from_slice(e.centre.as_slice());
            row[7..11].copy_from_slice(&e.quaternion());
            row[11..14].copy_from_slice(e.semi_axes.as_slice());
            row[14] = if e.physical { 1.0 } else { 0.0 };
        }
        if let Some(c) = self.vertex_masses {
            row[15..19].copy_from_slice(&c);
        }
        row
    }
}

impl BlockBody {
    /// The belief of parameter vector `p` (the block's own `len` entries).
    pub fn belief(&self, p: &[f64]) -> Belief {
        let tetrahedron = |masses: [f64; 4], inertia: Matrix3<f64>| {
            let m = p[0];
            let com = self.vertices.and_then(|x| {
                (m != 0.0).then(|| (0..4).map(|j| x[j] * masses[j]).sum::<Vector3<f64>>() / m)
            });
            Belief {
                mass: m,
                com,
                ellipsoid: Ellipsoid::of_inertia(m, &inertia, Vector3::zeros()),
                vertex_masses: Some(masses),
            }
        };
        match self.kind {
            "paper_body" => tetrahedron(
                ParameterBlock::vertex_masses(p),
                Matrix3::from_diagonal(&Vector3::new(p[1], p[2], p[3])),
            ),
            "paper_body_full" => tetrahedron(
                ParameterBlock::full_body_vertex_masses(p),
                Matrix3::new(p[1], p[2], p[3], p[2], p[4], p[5], p[3], p[5], p[6]),
            ),
            _ => {
                let mut a = [0.0; 10];
                a.copy_from_slice(&p[..10]);
                let offset = SpatialInertia::from_parameters(&a);
                let whole = SpatialInertia {
                    mass: self.known.mass + offset.mass,
                    first_moment: self.known.first_moment + offset.first_moment,
                    rotational: self.known.rotational + offset.rotational,
                };
                let com = whole.com();
                let ellipsoid = match (com, whole.inertia_about_com()) {
                    (Some(c), Some(i)) => Ellipsoid::of_inertia(whole.mass, &i, c),
                    _ => None,
                };
                Belief {
                    mass: whole.mass,
                    com,
                    ellipsoid,
                    vertex_masses: None,
                }
            }
        }
    }
}

/// The bodies of the controller's blocks that have one, drawn on the plant; `notes` gets a
/// line for each block that is not drawn and why.
///
/// A block's body is found in the plant by name; a controller body that the plant lacks
/// (e.g. a load body fixed to a link) is drawn on its nearest ancestor the plant has, through
/// fixed joints only.
pub fn block_bodies(
    plant: &Model,
    controller: &Model,
    blocks: &[ParameterBlock],
    notes: &mut Vec<String>,
) -> Result<Vec<BlockBody>> {
    let mut data = Data::new(controller);
    forward_kinematics(controller, &mut data, &vec![0.0; controller.nq()])?;
    let bodies = controller.bodies();
    let mut out = Vec::new();
    let mut offset = 0;
    for block in blocks {
        let len = block.len();
        let first = offset;
        offset += len;
        let (kind, body, vertex_indices) = match block {
            ParameterBlock::PaperBody { body, vertices, .. } => {
                ("paper_body", *body, Some(vertices))
            }
            ParameterBlock::PaperBodyFullInertia { body, vertices, .. } => {
                ("paper_body_full", *body, Some(vertices))
            }
            ParameterBlock::RigidBody { body, .. } => ("rigid_body", *body, None),
            ParameterBlock::JointDamping { name, .. } | ParameterBlock::Bmflc { name, .. } => {
                notes.push(format!(
                    "block '{name}' ({}) has no body to draw",
                    if matches!(block, ParameterBlock::JointDamping { .. }) {
                        "joint damping"
                    } else {
                        "BMFLC"
                    }
                ));
                continue;
            }
        };
        // Walk up through fixed joints to a body the plant has.
        let mut current = Some(body);
        let mut in_current = Pose::identity();
        let anchor = loop {
            let Some(c) = current else {
                break Some((None, in_current));
            };
            if let Ok(p) = plant.body_index(&bodies[c].name) {
                break Some((Some(p), in_current));
            }
            if !matches!(bodies[c].joint.kind, JointKind::Fixed) {
                break None;
            }
            in_current = bodies[c].placement.compose(&in_current);
            current = bodies[c].parent;
        };
        let Some((plant_body, in_plant_body)) = anchor else {
            notes.push(format!(
                "block '{}': the plant has no body '{}' (nor a body it is fixed to); its belief is not drawn",
                block.name(),
                bodies[body].name
            ));
            continue;
        };
        let (vertices, vertex_frames) = match vertex_indices {
            Some(v) => {
                let pose = data.body_pose(body).copied().unwrap_or_else(Pose::identity);
                let mut x = [Vector3::zeros(); 4];
                let mut names: [String; 4] = Default::default();
                for j in 0..4 {
                    let f = frame_pose(controller, &data, v[j])?;
                    x[j] = pose.rotation.transpose() * (f.translation - pose.translation);
                    names[j] = controller.frames()[v[j]].name.clone();
                }
                (Some(x), Some(names))
            }
            None => (None, None),
        };
        out.push(BlockBody {
            name: block.name().to_string(),
            kind,
            offset: first,
            len,
            plant_body,
            in_plant_body,
            vertices,
            vertex_frames,
            known: bodies[body].inertia,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper(vertices: [Vector3<f64>; 4]) -> BlockBody {
        BlockBody {
            name: "load".into(),
            kind: "paper_body",
            offset: 0,
            len: 7,
            plant_body: Some(0),
            in_plant_body: Pose::identity(),
            vertices: Some(vertices),
            vertex_frames: None,
            known: SpatialInertia::zero(),
        }
    }

    #[test]
    fn the_paper_body_centre_of_mass_is_the_weighted_vertices() {
        let x = [
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(0.0, 1.0, 0.0),
            Vector3::new(0.0, 0.0, 1.0),
            Vector3::new(0.0, 0.0, 0.0),
        ];
        // m = 4, c = (1, 1, 1, 1): the centroid of the tetrahedron's vertices.
        let b = paper(x).belief(&[4.0, 0.1, 0.2, 0.25, 1.0, 1.0, 1.0]);
        assert_eq!(b.mass, 4.0);
        assert!((b.com.unwrap() - Vector3::new(0.25, 0.25, 0.25)).norm() < 1e-15);
        assert_eq!(b.vertex_masses, Some([1.0, 1.0, 1.0, 1.0]));
        let e = b.ellipsoid.unwrap();
        assert_eq!(
            e.centre,
            Vector3::zeros(),
            "the paper body's inertia sits at its origin"
        );
        assert!(e.physical);
        // All the weight at vertex 1: the centre of mass is vertex 1.
        let b = paper(x).belief(&[2.0, 0.1, 0.1, 0.1, 2.0, 0.0, 0.0]);
        assert!((b.com.unwrap() - x[0]).norm() < 1e-15);
        assert_eq!(b.vertex_masses.unwrap()[3], 0.0);
        // No mass: no centre of mass, no physical ellipsoid.
        let b = paper(x).belief(&[0.0; 7]);
        assert!(b.com.is_none());
        assert!(!b.ellipsoid.unwrap().physical);
    }

    #[test]
    fn a_rigid_body_belief_adds_the_known_part() {
        let known =
            SpatialInertia::from_com(1.0, Vector3::new(0.2, 0.0, 0.0), Matrix3::identity() * 0.01);
        let block = BlockBody {
            name: "b".into(),
            kind: "rigid_body",
            offset: 0,
            len: 10,
            plant_body: Some(0),
            in_plant_body: Pose::identity(),
            vertices: None,
            vertex_frames: None,
            known,
        };
        // An offset of the same body doubles mass and first moment: same centre of mass.
        let b = block.belief(&known.parameters());
        assert_eq!(b.mass, 2.0);
        assert!((b.com.unwrap() - Vector3::new(0.2, 0.0, 0.0)).norm() < 1e-15);
        let e = b.ellipsoid.unwrap();
        assert!((e.centre - Vector3::new(0.2, 0.0, 0.0)).norm() < 1e-15);
        // A zero offset is the known body itself.
        let b = block.belief(&[0.0; 10]);
        assert_eq!(b.mass, 1.0);
        let row = b.to_row();
        assert_eq!(row.len(), BELIEF_ROW_NAMES.len());
        assert_eq!(row[0], 1.0);
        assert!(row[15].is_nan(), "a rigid body has no vertex masses");
    }
}
