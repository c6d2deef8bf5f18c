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

/// Largest absolute entry.
pub fn max_abs(m: &nalgebra::DMatrix<f64>) -> f64 {
    m.iter().fold(0.0f64, |a, x| a.max(x.abs()))
}
