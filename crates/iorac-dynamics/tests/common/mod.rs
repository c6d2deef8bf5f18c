//! Random chains shared by the property tests.
#![allow(dead_code)]

use iorac_dynamics::{BodySpec, Model, ModelBuilder, Pose, SpatialInertia};
use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;

/// Parameters of one random link.
#[derive(Clone, Debug)]
pub struct LinkParams {
    pub axis: [f64; 3],
    pub offset: [f64; 3],
    pub rot_axis: [f64; 3],
    pub rot_angle: f64,
    pub mass: f64,
    pub com: [f64; 3],
    pub moments: [f64; 3],
    pub inertia_rot: [f64; 3],
    pub fixed_child: bool,
}

fn v3(r: f64) -> impl Strategy<Value = [f64; 3]> {
    [-r..r, -r..r, -r..r]
}

pub fn link_strategy() -> impl Strategy<Value = LinkParams> {
    (
        v3(1.0),
        v3(0.5),
        v3(1.0),
        -3.0..3.0f64,
        0.1..5.0f64,
        v3(0.3),
        [0.01..0.5f64, 0.01..0.5f64, 0.01..0.5f64],
        v3(1.5),
        prop::bool::weighted(0.2),
    )
        .prop_filter("axis not tiny", |(a, ..)| {
            (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt() > 0.1
        })
        .prop_map(
            |(axis, offset, rot_axis, rot_angle, mass, com, moments, inertia_rot, fixed_child)| {
                LinkParams {
                    axis,
                    offset,
                    rot_axis,
                    rot_angle,
                    mass,
                    com,
                    moments,
                    inertia_rot,
                    fixed_child,
                }
            },
        )
}

fn rotation(axis: &[f64; 3], angle: f64) -> Matrix3<f64> {
    let a = Vector3::from(*axis);
    if a.norm() < 1e-9 {
        return Matrix3::identity();
    }
    nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(a), angle).into_inner()
}

/// Builds a chain of revolute joints; a link flagged `fixed_child` carries an extra body on
/// a fixed joint (so fixed joints are exercised too).
pub fn build_chain(links: &[LinkParams]) -> Model {
    let mut b = ModelBuilder::new();
    let mut parent: Option<String> = None;
    for (i, l) in links.iter().enumerate() {
        // Triangle inequality holds for moments a, b, c with c <= a + b: sort and clamp.
        let mut m = l.moments;
        m.sort_by(|x, y| x.partial_cmp(y).unwrap());
        m[2] = m[2].min(m[0] + m[1]);
        let r = rotation(&l.inertia_rot, 1.0);
        let ic = r * Matrix3::from_diagonal(&Vector3::from(m)) * r.transpose();
        let inertia = SpatialInertia::from_com(l.mass, Vector3::from(l.com), ic);
        let placement = Pose::new(rotation(&l.rot_axis, l.rot_angle), Vector3::from(l.offset));
        let name = format!("link{i}");
        b.add_body(
            BodySpec::revolute(
                &name,
                parent.as_deref(),
                placement,
                Vector3::from(l.axis),
                inertia,
            )
            .with_damping(0.05),
        )
        .unwrap();
        if l.fixed_child {
            let fixed = format!("tool{i}");
            let p = Pose::new(rotation(&l.com, 0.4), Vector3::from(l.com) * 2.0);
            b.add_body(BodySpec::fixed(&fixed, Some(&name), p, inertia))
                .unwrap();
        }
        b.add_frame(
            &format!("frame{i}"),
            &name,
            Pose::from_translation(Vector3::from(l.com)),
        )
        .unwrap();
        parent = Some(name);
    }
    b.build()
}

/// A random chain with a state (q, qdot, v, a).
pub type ChainAndState = (Vec<LinkParams>, Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>);

pub fn chain_and_state() -> impl Strategy<Value = ChainAndState> {
    (1usize..=7).prop_flat_map(|n| {
        (
            prop::collection::vec(link_strategy(), n),
            prop::collection::vec(-3.0..3.0f64, n),
            prop::collection::vec(-2.0..2.0f64, n),
            prop::collection::vec(-2.0..2.0f64, n),
            prop::collection::vec(-2.0..2.0f64, n),
        )
    })
}

/// The Coriolis matrix built from Christoffel symbols of the first kind recovered by
/// unit-velocity inverse-dynamics calls at `q`: with `c(v) = ID(q, v, v, 0) - g(q)`,
/// `Gamma_:jk = (c(e_j + e_k) - c(e_j) - c(e_k)) / 2` (`c(e_j)` on the diagonal) and
/// `C_ij = sum_k Gamma_ijk qdot_k`. The oracle of the Christoffel factorisation.
pub fn christoffel_by_unit_velocities(
    model: &Model,
    data: &mut iorac_dynamics::Data,
    q: &[f64],
    qd: &[f64],
) -> nalgebra::DMatrix<f64> {
    use iorac_dynamics::{generalized_gravity, inverse_dynamics, Factorisation};
    use nalgebra::{DMatrix, DVector};
    let n = model.nq();
    let zero = vec![0.0; n];
    let g = generalized_gravity(model, data, q).unwrap().clone();
    let mut c_of = |v: &[f64]| -> DVector<f64> {
        inverse_dynamics(model, data, q, v, v, &zero, Factorisation::Christoffel).unwrap() - &g
    };
    let unit = |j: usize| {
        let mut e = vec![0.0; n];
        e[j] = 1.0;
        e
    };
    let cj: Vec<DVector<f64>> = (0..n).map(|j| c_of(&unit(j))).collect();
    let mut built = DMatrix::zeros(n, n);
    for j in 0..n {
        for k in 0..n {
            let gamma = if j == k {
                cj[j].clone()
            } else {
                let mut e = unit(j);
                e[k] = 1.0;
                (c_of(&e) - &cj[j] - &cj[k]) * 0.5
            };
            for i in 0..n {
                built[(i, j)] += gamma[i] * qd[k];
            }
        }
    }
    built
}

/// Largest |ID(q, 0, 0, e_j) - g(q) - M e_j| over the columns j of `m` = M(q): column j of
/// M is the inverse dynamics of a unit acceleration.
pub fn unit_acceleration_defect(
    model: &Model,
    data: &mut iorac_dynamics::Data,
    q: &[f64],
    m: &nalgebra::DMatrix<f64>,
) -> f64 {
    use iorac_dynamics::{generalized_gravity, inverse_dynamics, Factorisation};
    let n = model.nq();
    let g = generalized_gravity(model, data, q).unwrap().clone();
    let zero = vec![0.0; n];
    let mut worst = 0.0f64;
    for j in 0..n {
        let mut e = vec![0.0; n];
        e[j] = 1.0;
        let tau =
            inverse_dynamics(model, data, q, &zero, &zero, &e, Factorisation::Christoffel).unwrap();
        for i in 0..n {
            worst = worst.max((tau[i] - g[i] - m[(i, j)]).abs());
        }
    }
    worst
}

/// Skewness of `Mdot - 2C` for factorisation `f` at `(q, qdot)`, with `Mdot` by central
/// differences along qdot (step 1e-6: truncation ~1e-12 |M'''|, round-off ~1e-10 |M|):
/// returns `(max |N + N^T|, max |C qdot - (bias - g)|, scale)` with the scale
/// `1 + |M| (1 + |qdot|)` the defects are to be compared with.
pub fn skew_and_bias_defects(
    model: &Model,
    data: &mut iorac_dynamics::Data,
    q: &[f64],
    qd: &[f64],
    f: iorac_dynamics::Factorisation,
) -> (f64, f64, f64) {
    use iorac_dynamics::{bias_force, coriolis_matrix, generalized_gravity, inertia_matrix};
    let h = 1e-6;
    let qp: Vec<f64> = q.iter().zip(qd).map(|(a, b)| a + h * b).collect();
    let qm: Vec<f64> = q.iter().zip(qd).map(|(a, b)| a - h * b).collect();
    let mp = inertia_matrix(model, data, &qp).unwrap().clone();
    let mm = inertia_matrix(model, data, &qm).unwrap().clone();
    let mdot = (mp - &mm) / (2.0 * h);
    let scale = 1.0 + max_abs(&mm) * (1.0 + qd.iter().fold(0.0f64, |a, x| a.max(x.abs())));
    let bias = bias_force(model, data, q, qd).unwrap().clone();
    let g = generalized_gravity(model, data, q).unwrap().clone();
    let c = coriolis_matrix(model, data, q, qd, f).unwrap().clone();
    let skew = &mdot - &c * 2.0;
    let cqd = &c * nalgebra::DVector::from_column_slice(qd);
    (
        max_abs(&(&skew + skew.transpose())),
        (cqd - (bias - g)).amax(),
        scale,
    )
}

/// Largest absolute entry.
pub fn max_abs(m: &nalgebra::DMatrix<f64>) -> f64 {
    m.iter().fold(0.0f64, |a, x| a.max(x.abs()))
}

/// Joint kinds of a random tree link.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TreeJoint {
    Revolute,
    Continuous,
    Prismatic,
    Fixed,
}

impl TreeJoint {
    fn urdf(self) -> &'static str {
        match self {
            TreeJoint::Revolute => "revolute",
            TreeJoint::Continuous => "continuous",
            TreeJoint::Prismatic => "prismatic",
            TreeJoint::Fixed => "fixed",
        }
    }
}

/// Inertial data of a random tree link.
#[derive(Clone, Copy, Debug)]
pub enum TreeInertial {
    /// A rigid body: mass, COM, rotation of the principal axes (rpy), principal moments
    /// (sorted and clamped to the triangle inequality when written).
    Body {
        mass: f64,
        com: [f64; 3],
        rpy: [f64; 3],
        moments: [f64; 3],
    },
    /// A point mass at `com` (zero tensor).
    PointMass { mass: f64, com: [f64; 3] },
    /// No `<inertial>` element: a massless frame.
    Massless,
}

/// One link of a random tree: parent link index (0 is the root), joint, axis, placement.
#[derive(Clone, Debug)]
pub struct TreeLink {
    pub parent: usize,
    pub joint: TreeJoint,
    pub axis: [f64; 3],
    pub xyz: [f64; 3],
    pub rpy: [f64; 3],
    pub inertial: TreeInertial,
}

fn inertial_strategy() -> impl Strategy<Value = TreeInertial> {
    prop_oneof![
        5 => (0.2..4.0f64, v3(0.2), v3(3.0), [0.005..0.3f64, 0.005..0.3f64, 0.005..0.3f64])
            .prop_map(|(mass, com, rpy, moments)| TreeInertial::Body { mass, com, rpy, moments }),
        1 => (1e-4..0.5f64, v3(0.2)).prop_map(|(mass, com)| TreeInertial::PointMass { mass, com }),
        2 => Just(TreeInertial::Massless),
    ]
}

fn tree_joint_strategy() -> impl Strategy<Value = TreeJoint> {
    prop_oneof![
        3 => Just(TreeJoint::Revolute),
        1 => Just(TreeJoint::Continuous),
        2 => Just(TreeJoint::Prismatic),
        2 => Just(TreeJoint::Fixed),
    ]
}

/// Random trees of 2-9 links with revolute, continuous, prismatic and fixed joints, rigid
/// bodies, point masses and massless frames. Every moving joint carries a rigid body in its
/// subtree (so M is positive definite); axes are generic or along a coordinate axis.
pub fn tree_strategy() -> impl Strategy<Value = Vec<TreeLink>> {
    (2usize..=9)
        .prop_flat_map(|n| {
            let links: Vec<_> = (0..n)
                .map(|i| {
                    (
                        0..=i,
                        tree_joint_strategy(),
                        prop_oneof![
                            2 => v3(1.0),
                            1 => prop_oneof![Just([1.0, 0.0, 0.0]), Just([0.0, 1.0, 0.0]), Just([0.0, 0.0, 1.0])],
                        ],
                        v3(0.4),
                        v3(3.0),
                        inertial_strategy(),
                    )
                })
                .collect();
            links
        })
        .prop_filter("axes not tiny", |links| {
            links.iter().all(|l| l.2.iter().map(|x| x * x).sum::<f64>() > 0.01)
        })
        .prop_map(|raw| {
            let mut links: Vec<TreeLink> = raw
                .into_iter()
                .map(|(parent, joint, axis, xyz, rpy, inertial)| TreeLink {
                    parent,
                    joint,
                    axis,
                    xyz,
                    rpy,
                    inertial,
                })
                .collect();
            // A moving joint whose subtree has no rigid body gets one.
            let n = links.len();
            let mut has_body = vec![false; n + 1];
            for i in (0..n).rev() {
                let own = matches!(links[i].inertial, TreeInertial::Body { .. });
                has_body[i + 1] |= own;
                if links[i].joint != TreeJoint::Fixed && !has_body[i + 1] {
                    links[i].inertial = TreeInertial::Body {
                        mass: 1.0,
                        com: [0.05, -0.03, 0.1],
                        rpy: [0.3, -0.2, 0.5],
                        moments: [0.02, 0.03, 0.04],
                    };
                    has_body[i + 1] = true;
                }
                let parent = links[i].parent;
                has_body[parent] |= has_body[i + 1];
            }
            links
        })
        .prop_filter("at least one moving joint", |links| tree_dofs(links) > 0)
}

/// The URDF document of a random tree: root `base`, links `l1..ln`, joints `j1..jn`.
pub fn tree_urdf(links: &[TreeLink]) -> String {
    let f = |v: &[f64; 3]| format!("{:e} {:e} {:e}", v[0], v[1], v[2]);
    let mut s =
        String::from("<?xml version=\"1.0\"?>\n<robot name=\"tree\">\n<link name=\"base\"/>\n");
    for (i, l) in links.iter().enumerate() {
        let name = format!("l{}", i + 1);
        match l.inertial {
            TreeInertial::Massless => s += &format!("<link name=\"{name}\"/>\n"),
            TreeInertial::PointMass { mass, com } => {
                s += &format!(
                    "<link name=\"{name}\"><inertial><origin xyz=\"{}\"/><mass value=\"{mass:e}\"/>\
                     <inertia ixx=\"0\" ixy=\"0\" ixz=\"0\" iyy=\"0\" iyz=\"0\" izz=\"0\"/></inertial></link>\n",
                    f(&com)
                )
            }
            TreeInertial::Body { mass, com, rpy, moments } => {
                let mut m = moments;
                m.sort_by(|x, y| x.partial_cmp(y).unwrap());
                m[2] = m[2].min(m[0] + m[1]);
                s += &format!(
                    "<link name=\"{name}\"><inertial><origin xyz=\"{}\" rpy=\"{}\"/><mass value=\"{mass:e}\"/>\
                     <inertia ixx=\"{:e}\" ixy=\"0\" ixz=\"0\" iyy=\"{:e}\" iyz=\"0\" izz=\"{:e}\"/></inertial></link>\n",
                    f(&com),
                    f(&rpy),
                    m[0],
                    m[1],
                    m[2]
                )
            }
        }
    }
    for (i, l) in links.iter().enumerate() {
        let parent = if l.parent == 0 {
            "base".to_string()
        } else {
            format!("l{}", l.parent)
        };
        let limit = match l.joint {
            TreeJoint::Revolute => "<limit lower=\"-3\" upper=\"3\" effort=\"50\" velocity=\"4\"/>",
            TreeJoint::Prismatic => {
                "<limit lower=\"-0.5\" upper=\"0.5\" effort=\"200\" velocity=\"1\"/>"
            }
            _ => "",
        };
        s += &format!(
            "<joint name=\"j{}\" type=\"{}\"><parent link=\"{parent}\"/><child link=\"l{}\"/>\
             <origin xyz=\"{}\" rpy=\"{}\"/><axis xyz=\"{}\"/>{limit}</joint>\n",
            i + 1,
            l.joint.urdf(),
            i + 1,
            f(&l.xyz),
            f(&l.rpy),
            f(&l.axis)
        );
    }
    s + "</robot>\n"
}

/// Number of moving joints of a random tree.
pub fn tree_dofs(links: &[TreeLink]) -> usize {
    links.iter().filter(|l| l.joint != TreeJoint::Fixed).count()
}

/// A random tree with a state (q, qdot, v, a) of 9 entries each (use the first nq).
pub type TreeAndState = (Vec<TreeLink>, Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>);

pub fn tree_and_state() -> impl Strategy<Value = TreeAndState> {
    let s = || prop::collection::vec(-1.5..1.5f64, 9);
    (tree_strategy(), s(), s(), s(), s())
}

/// A closed chain with prismatic joints: a crank (revolute z) and an arm (revolute y) carry
/// the frame `tip`; a Cartesian slider (prismatic x, y, z) carries the frame `pin`; the
/// closure `tip = pin` (position, 3 rows) leaves the crank and arm joints independent and
/// the three slides dependent (their Jacobian block is a rotation: never singular).
pub fn prismatic_closed_chain() -> (Model, iorac_dynamics::Reduction) {
    use iorac_dynamics::{Coincidence, ConstraintSet, FrameCoincidence, Reduction};
    let body = |m: f64, c: [f64; 3]| {
        SpatialInertia::from_com(
            m,
            Vector3::from(c),
            Matrix3::new(0.02, 0.001, 0.0, 0.001, 0.03, -0.002, 0.0, -0.002, 0.025),
        )
    };
    let mut b = ModelBuilder::new();
    b.add_body(
        BodySpec::revolute(
            "crank",
            None,
            Pose::identity(),
            Vector3::z(),
            body(1.2, [0.15, 0.0, 0.02]),
        )
        .with_joint_name("q_crank"),
    )
    .unwrap();
    b.add_body(
        BodySpec::revolute(
            "arm",
            Some("crank"),
            Pose::new(rotation(&[0.2, 0.1, 0.3], 0.4), Vector3::new(0.3, 0.0, 0.0)),
            Vector3::y(),
            body(0.8, [0.2, 0.01, 0.05]),
        )
        .with_joint_name("q_arm"),
    )
    .unwrap();
    b.add_frame(
        "tip",
        "arm",
        Pose::from_translation(Vector3::new(0.4, 0.0, 0.1)),
    )
    .unwrap();
    let slides = [
        ("slide_x", Vector3::x()),
        ("slide_y", Vector3::y()),
        ("slide_z", Vector3::new(0.1, 0.2, 1.0)),
    ];
    let mut parent: Option<&str> = None;
    for (k, (name, axis)) in slides.iter().enumerate() {
        let placement = if k == 0 {
            Pose::new(rotation(&[0.0, 0.0, 1.0], 0.3), Vector3::new(0.5, 0.2, 0.0))
        } else {
            Pose::identity()
        };
        b.add_body(
            BodySpec::prismatic(name, parent, placement, *axis, body(0.5, [0.02, 0.0, 0.01]))
                .with_joint_name(&format!("q_{name}"))
                .with_damping(0.3),
        )
        .unwrap();
        parent = Some(name);
    }
    b.add_frame("pin", "slide_z", Pose::identity()).unwrap();
    let model = b.build();
    let mut set = ConstraintSet::new(&model);
    set.push(
        FrameCoincidence::new(&model, "pin_joint", "tip", "pin", Coincidence::Position).unwrap(),
    )
    .unwrap();
    let reduction = Reduction::from_joint_names(&model, set, &["q_crank", "q_arm"]).unwrap();
    (model, reduction)
}
