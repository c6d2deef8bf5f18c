//! Eq. (16) for the full-inertia paper body on a tree, and on a reduced model:
//! `J_p,r^T p + u_f,r = M_r(p) zeta_dot_r + C_r(p) zeta_r + h_r(p)` with
//! `M_r = T^T M T`, `C_r = T^T C T + T^T M Tdot`, `h_r = T^T (g + D qdot)`, computed here from
//! the inertia and Coriolis matrices of a model that holds `p` explicitly (a different code
//! path from the plant view's inverse dynamics).

use iorac_control::{
    AnyPlant, CoriolisMode, DampingVelocity, ParameterBlock, PlantModel, ReducedPlant, TreePlant,
};
use iorac_dynamics::{
    coriolis_matrix, damping_force, generalized_gravity, inertia_matrix, BodySpec, Data,
    Factorisation, Model, ModelBuilder, Pose, SpatialInertia,
};
use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Vector3};
use proptest::prelude::*;

const N: usize = 5;

/// A 5-joint chain with a payload body (fixed to the last link, rotated) that carries
/// `payload_inertia`, four tetrahedron vertex frames on the payload with point weights
/// `weights`, and joint damping `damping`.
fn chain(payload_inertia: SpatialInertia, weights: [f64; 4], damping: [f64; N]) -> Model {
    chain_with_com(
        payload_inertia,
        weights,
        damping,
        Vector3::new(0.03, 0.08, -0.01),
    )
}

/// [`chain`] with the links' centre of mass at `com` (link axes).
fn chain_with_com(
    payload_inertia: SpatialInertia,
    weights: [f64; 4],
    damping: [f64; N],
    com: Vector3<f64>,
) -> Model {
    let mut b = ModelBuilder::new().validate_inertia(false);
    let axes = [
        Vector3::z(),
        Vector3::y(),
        Vector3::x(),
        Vector3::new(0.0, 0.6, 0.8),
        Vector3::z(),
    ];
    let mut parent: Option<String> = None;
    for (i, axis) in axes.iter().enumerate() {
        let inertia = SpatialInertia::from_com(
            0.4 + 0.1 * i as f64,
            com,
            Matrix3::new(0.01, 0.001, 0.0, 0.001, 0.02, 0.002, 0.0, 0.002, 0.015),
        );
        let placement = Pose::new(
            Rotation3::from_euler_angles(0.1, -0.2, 0.3).into_inner(),
            Vector3::new(0.02, 0.15, 0.01),
        );
        let name = format!("link{i}");
        b.add_body(
            BodySpec::revolute(&name, parent.as_deref(), placement, *axis, inertia)
                .with_damping(damping[i]),
        )
        .unwrap();
        parent = Some(name);
    }
    let payload_pose = Pose::new(
        Rotation3::from_euler_angles(0.0, 0.0, -0.17).into_inner(),
        Vector3::new(-0.001, 0.062, 0.028),
    );
    b.add_body(
        BodySpec::fixed("payload", Some("link4"), payload_pose, payload_inertia)
            .with_gravity(false),
    )
    .unwrap();
    let r = 0.163;
    let a = 1.0 / 6f64.sqrt();
    let c = 1.0 / 3f64.sqrt();
    let vertices = [
        Vector3::new(-1.0, -a, -c),
        Vector3::new(1.0, -a, -c),
        Vector3::new(0.0, -a, 2.0 * c),
        Vector3::new(0.0, 3.0 * a, 0.0),
    ];
    for (j, v) in vertices.iter().enumerate() {
        b.add_frame(&format!("v{j}"), "payload", Pose::from_translation(v * r))
            .unwrap();
        b.add_point_weight(&format!("v{j}"), weights[j]).unwrap();
    }
    b.build()
}

fn full_inertia(p: &[f64]) -> SpatialInertia {
    SpatialInertia {
        mass: p[0],
        first_moment: Vector3::zeros(),
        rotational: Matrix3::new(p[1], p[2], p[3], p[2], p[4], p[5], p[3], p[5], p[6]),
    }
}

/// The controller's view: payload and vertex weights empty, no damping in the model; blocks
/// full-inertia body, damping on every joint, BMFLC on joints 0 and 1.
fn plant_view(time_in_regressor: bool) -> TreePlant {
    let known = chain(SpatialInertia::zero(), [0.0; 4], [0.0; N]);
    let payload = known.body_index("payload").unwrap();
    let vertices = [0, 1, 2, 3].map(|j| known.frame_index(&format!("v{j}")).unwrap());
    let blocks = vec![
        ParameterBlock::PaperBodyFullInertia {
            name: "hand".into(),
            body: payload,
            vertices,
        },
        ParameterBlock::JointDamping {
            name: "damping".into(),
            coordinates: (0..N).collect(),
        },
        ParameterBlock::Bmflc {
            name: "bmflc".into(),
            coordinates: vec![0, 1],
            frequencies: vec![12.0, 20.0, 31.0],
            time_in_regressor,
        },
    ];
    TreePlant::new(
        known,
        blocks,
        CoriolisMode::Exact(Factorisation::Christoffel),
        DMatrix::identity(N, N),
    )
    .unwrap()
}

/// `[hand (10), damping (5), bmflc (12)]` from the strategy's values; the inertia is made
/// positive definite so that the truth model is a physical body.
fn parameters(hand: &[f64], damping: &[f64], bmflc: &[f64]) -> Vec<f64> {
    let mut p = hand.to_vec();
    // I = L L^T + 1e-3 I from the six entries.
    let l = Matrix3::new(p[1], 0.0, 0.0, p[2], p[4], 0.0, p[3], p[5], p[6]);
    let i = l * l.transpose() + Matrix3::identity() * 1e-3;
    p[1..7].copy_from_slice(&[
        i[(0, 0)],
        i[(0, 1)],
        i[(0, 2)],
        i[(1, 1)],
        i[(1, 2)],
        i[(2, 2)],
    ]);
    p.extend_from_slice(damping);
    p.extend_from_slice(bmflc);
    p
}

/// BMFLC generalized force on joints 0, 1 at time t for amplitudes `a` (3 frequencies).
fn bmflc_force(t: f64, a: &[f64], time_in_regressor: bool) -> DVector<f64> {
    let w = [12.0, 20.0, 31.0];
    let tt = if time_in_regressor { t } else { 0.0 };
    let mut f = DVector::zeros(N);
    for ch in 0..2 {
        for (i, wi) in w.iter().enumerate() {
            f[ch] += a[ch * 6 + i] * (wi * tt).sin() + a[ch * 6 + 3 + i] * (wi * tt).cos();
        }
    }
    f
}

struct Truth {
    mass: DMatrix<f64>,
    coriolis: DMatrix<f64>,
    h: DVector<f64>,
}

/// M(p), C(p, qdot), h(p) = g(p) + D(p) qdot + BMFLC of the model holding `p`.
fn truth(p: &[f64], t: f64, q: &[f64], qdot: &[f64], time_in_regressor: bool) -> Truth {
    let c = [p[7], p[8], p[9], p[0] - p[7] - p[8] - p[9]];
    let mut damping = [0.0; N];
    damping.copy_from_slice(&p[10..10 + N]);
    let model = chain(full_inertia(&p[..10]), c, damping);
    let mut data = Data::new(&model);
    let mass = inertia_matrix(&model, &mut data, q).unwrap().clone();
    let coriolis = coriolis_matrix(&model, &mut data, q, qdot, Factorisation::Christoffel)
        .unwrap()
        .clone();
    let mut d = DVector::zeros(N);
    damping_force(&model, qdot, &mut d).unwrap();
    let h = generalized_gravity(&model, &mut data, q).unwrap().clone()
        + d
        + bmflc_force(t, &p[10 + N..], time_in_regressor);
    Truth { mass, coriolis, h }
}

fn v(n: usize, lo: f64, hi: f64) -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(lo..hi, n)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, .. ProptestConfig::default() })]

    /// Eq. (16) on the tree for the full-inertia paper body together with damping and BMFLC.
    #[test]
    fn eq16_full_inertia_body_on_the_tree(q in v(N, -1.5, 1.5), qd in v(N, -2.0, 2.0),
                                          zeta in v(N, -2.0, 2.0), zeta_dot in v(N, -3.0, 3.0),
                                          hand in v(10, -0.3, 0.8), damping in v(N, 0.0, 0.3),
                                          bmflc in v(12, -0.5, 0.5), t in 0.0..10.0f64,
                                          timed in any::<bool>()) {
        let mut plant = plant_view(timed);
        let p = parameters(&hand, &damping, &bmflc);
        let mut ff = DVector::zeros(N);
        let mut jp = DMatrix::zeros(plant.np(), N);
        plant.evaluate(t, &q, &qd, &zeta, &zeta_dot, &p, &mut ff, &mut jp).unwrap();
        let tr = truth(&p, t, &q, &qd, timed);
        let expected = &tr.mass * DVector::from_column_slice(&zeta_dot)
            + &tr.coriolis * DVector::from_column_slice(&zeta) + &tr.h;
        let err = (&ff - &expected).amax();
        prop_assert!(err <= 1e-11 * (1.0 + expected.amax()), "tree: {err:e}");
        // The estimate enters linearly: J_p^T p = feed-forward(p) - feed-forward(0).
        let mut ff0 = DVector::zeros(N);
        plant.evaluate(t, &q, &qd, &zeta, &zeta_dot, &vec![0.0; p.len()], &mut ff0, &mut jp).unwrap();
        let via_jp = jp.transpose() * DVector::from_column_slice(&p) + &ff0;
        prop_assert!((&via_jp - &ff).amax() <= 1e-12 * (1.0 + ff.amax()));
        // M(p) of the plant view equals the truth's inertia matrix.
        let mut m = DMatrix::zeros(N, N);
        plant.inertia_matrix_at(&q, &p, &mut m).unwrap();
        prop_assert!((&m - &tr.mass).amax() <= 1e-12 * (1.0 + tr.mass.amax()));
    }

    /// Eq. (16) on a reduced model with an arbitrary constraint map: the identity is
    /// algebraic in (T, Tdot), so random maps test the mapping of every block.
    #[test]
    fn eq16_on_the_reduced_model(q in v(N, -1.5, 1.5), qd_r in v(2, -2.0, 2.0),
                                 zeta in v(2, -2.0, 2.0), zeta_dot in v(2, -3.0, 3.0),
                                 lower in v(3 * 2, -1.0, 1.0), lower_dot in v(N * 2, -1.0, 1.0),
                                 hand in v(10, -0.3, 0.8), damping in v(N, 0.0, 0.3),
                                 bmflc in v(12, -0.5, 0.5), t in 0.0..10.0f64,
                                 timed in any::<bool>()) {
        let mut t_map = DMatrix::zeros(N, 2);
        t_map[(0, 0)] = 1.0;
        t_map[(1, 1)] = 1.0;
        for i in 0..3 {
            for k in 0..2 {
                t_map[(2 + i, k)] = lower[2 * i + k];
            }
        }
        // Tdot of the form [0; *] as for T = [I; -J_rho^-1 J_q].
        let mut t_dot = DMatrix::zeros(N, 2);
        for i in 2..N {
            for k in 0..2 {
                t_dot[(i, k)] = lower_dot[2 * i + k];
            }
        }
        let mut ju = DMatrix::zeros(2, N);
        ju[(0, 3)] = 1.0;
        ju[(1, 4)] = 0.8;
        ju[(1, 2)] = 0.3;
        let mut reduced = ReducedPlant::new(plant_view(timed), vec![0, 1], 2).unwrap();
        reduced.set_state(&q, &t_map, &t_dot, &ju).unwrap();
        let p = parameters(&hand, &damping, &bmflc);
        let mut ff = DVector::zeros(2);
        let mut jp = DMatrix::zeros(reduced.np(), 2);
        reduced.evaluate(t, &q[..2], &qd_r, &zeta, &zeta_dot, &p, &mut ff, &mut jp).unwrap();
        let qd = &t_map * DVector::from_column_slice(&qd_r);
        let tr = truth(&p, t, &q, qd.as_slice(), timed);
        let mass_r = t_map.transpose() * &tr.mass * &t_map;
        let coriolis_r = t_map.transpose() * &tr.coriolis * &t_map + t_map.transpose() * &tr.mass * &t_dot;
        let h_r = t_map.transpose() * &tr.h;
        let expected = &mass_r * DVector::from_column_slice(&zeta_dot)
            + &coriolis_r * DVector::from_column_slice(&zeta) + h_r;
        let err = (&ff - &expected).amax();
        prop_assert!(err <= 1e-11 * (1.0 + expected.amax()), "reduced: {err:e}");
        let mut ff0 = DVector::zeros(2);
        reduced.evaluate(t, &q[..2], &qd_r, &zeta, &zeta_dot, &vec![0.0; p.len()], &mut ff0, &mut jp).unwrap();
        let via_jp = jp.transpose() * DVector::from_column_slice(&p) + &ff0;
        prop_assert!((&via_jp - &ff).amax() <= 1e-12 * (1.0 + ff.amax()));
        let mut m_r = DMatrix::zeros(2, 2);
        reduced.inertia_matrix_at(&q[..2], &p, &mut m_r).unwrap();
        prop_assert!((&m_r - &mass_r).amax() <= 1e-12 * (1.0 + mass_r.amax()));
        prop_assert!((reduced.input_jacobian() - &ju * &t_map).amax() < 1e-15);
    }
}

#[test]
fn external_damping_velocity_replaces_the_damping_regressor() {
    let q = [0.1, -0.2, 0.3, 0.05, -0.4];
    let mut t_map = DMatrix::zeros(N, 2);
    t_map[(0, 0)] = 1.0;
    t_map[(1, 1)] = 1.0;
    t_map[(2, 0)] = 0.4;
    t_map[(3, 1)] = -0.7;
    t_map[(4, 0)] = 0.2;
    let t_dot = DMatrix::zeros(N, 2);
    let ju = DMatrix::from_fn(2, N, |i, j| if j == 3 + i { 1.0 } else { 0.0 });
    let mut reduced = ReducedPlant::new(plant_view(true), vec![0, 1], 2)
        .unwrap()
        .with_damping_velocity(DampingVelocity::External);
    reduced.set_state(&q, &t_map, &t_dot, &ju).unwrap();
    let external = [0.3, -0.1, 0.7, 0.2, -0.5];
    reduced.set_damping_velocity(&external).unwrap();
    let mut ff = DVector::zeros(2);
    let mut jp = DMatrix::zeros(reduced.np(), 2);
    let p = vec![0.0; reduced.np()];
    reduced
        .evaluate(
            0.0,
            &q[..2],
            &[0.5, 0.5],
            &[0.1, 0.2],
            &[0.0, 0.0],
            &p,
            &mut ff,
            &mut jp,
        )
        .unwrap();
    // damping rows 10..15 are diag(external) T
    for (k, e) in external.iter().enumerate() {
        for c in 0..2 {
            assert!((jp[(10 + k, c)] - e * t_map[(k, c)]).abs() < 1e-15);
        }
    }
}

#[test]
fn evaluation_without_state_or_with_a_mismatched_configuration_is_an_error() {
    let mut reduced = ReducedPlant::new(plant_view(true), vec![0, 1], 2).unwrap();
    let np = reduced.np();
    let mut ff = DVector::zeros(2);
    let mut jp = DMatrix::zeros(np, 2);
    let p = vec![0.0; np];
    let err = reduced
        .evaluate(
            0.0,
            &[0.0, 0.0],
            &[0.0; 2],
            &[0.0; 2],
            &[0.0; 2],
            &p,
            &mut ff,
            &mut jp,
        )
        .unwrap_err();
    assert!(err.to_string().contains("set_state"), "{err}");
    let mut t_map = DMatrix::zeros(N, 2);
    t_map[(0, 0)] = 1.0;
    t_map[(1, 1)] = 1.0;
    let ju = DMatrix::from_fn(2, N, |i, j| if j == 3 + i { 1.0 } else { 0.0 });
    reduced
        .set_state(
            &[0.1, 0.2, 0.0, 0.0, 0.0],
            &t_map,
            &DMatrix::zeros(N, 2),
            &ju,
        )
        .unwrap();
    let err = reduced
        .evaluate(
            0.0,
            &[0.1, 0.3],
            &[0.0; 2],
            &[0.0; 2],
            &[0.0; 2],
            &p,
            &mut ff,
            &mut jp,
        )
        .unwrap_err();
    assert!(err.to_string().contains("reduced coordinate 1"), "{err}");
    // A wrongly shaped map is rejected with its name.
    let err = reduced
        .set_state(
            &[0.1, 0.2, 0.0, 0.0, 0.0],
            &DMatrix::zeros(N, 3),
            &DMatrix::zeros(N, 2),
            &ju,
        )
        .unwrap_err();
    assert!(err.to_string().contains("constraint map T"), "{err}");
    // Independent coordinates must be distinct and in range.
    assert!(ReducedPlant::new(plant_view(true), vec![0, 0], 2).is_err());
    assert!(ReducedPlant::new(plant_view(true), vec![0, 9], 2).is_err());
}

#[test]
fn full_inertia_body_is_refused_by_the_reference_factorisation() {
    let known = chain_with_com(SpatialInertia::zero(), [0.0; 4], [0.0; N], Vector3::zeros());
    let payload = known.body_index("payload").unwrap();
    let vertices = [0, 1, 2, 3].map(|j| known.frame_index(&format!("v{j}")).unwrap());
    let err = AnyPlant::tree_view(
        known,
        vec![ParameterBlock::PaperBodyFullInertia {
            name: "hand".into(),
            body: payload,
            vertices,
        }],
        CoriolisMode::Reference { fd_step: 0.002 },
        DMatrix::identity(N, N),
    )
    .unwrap_err();
    assert!(err.to_string().contains("full-inertia"), "{err}");
}
