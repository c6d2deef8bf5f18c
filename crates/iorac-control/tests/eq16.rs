//! Eq. (16) for every parameter block on random states:
//! `J_p^T p + u_f = M(p) zeta_dot + C(p) zeta + h(p)`, where the right-hand side is the
//! inverse dynamics of a model that contains the parameters `p` explicitly.

use iorac_control::{CoriolisMode, ParameterBlock, PlantModel, TreePlant};
use iorac_dynamics::{
    damping_force, inverse_dynamics, BodySpec, Data, Factorisation, Model, ModelBuilder, Pose,
    SpatialInertia,
};
use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Vector3};
use proptest::prelude::*;

/// A 4-joint arm; `payload` is a body fixed to the last link carrying `payload_inertia`,
/// with four tetrahedron vertex frames; `weights` are point masses at those vertices; the
/// joint damping is `damping`; `gravity_on_payload` switches the payload's own weight.
fn arm(
    payload_inertia: SpatialInertia,
    weights: [f64; 4],
    damping: [f64; 4],
    gravity_on_payload: bool,
) -> Model {
    let mut b = ModelBuilder::new().validate_inertia(false);
    let axes = [
        Vector3::z(),
        Vector3::y(),
        Vector3::x(),
        Vector3::new(0.0, 0.6, 0.8),
    ];
    let mut parent: Option<String> = None;
    for i in 0..4 {
        let inertia = SpatialInertia::from_com(
            1.5,
            Vector3::new(0.05, 0.1, 0.02),
            Matrix3::new(0.03, 0.002, 0.0, 0.002, 0.02, 0.001, 0.0, 0.001, 0.025),
        );
        let placement = Pose::new(
            Rotation3::from_euler_angles(0.2, -0.1, 0.3).into_inner(),
            Vector3::new(0.05, 0.25, 0.0),
        );
        let name = format!("link{i}");
        b.add_body(
            BodySpec::revolute(&name, parent.as_deref(), placement, axes[i], inertia)
                .with_damping(damping[i]),
        )
        .unwrap();
        parent = Some(name);
    }
    b.add_body(
        BodySpec::fixed("payload", Some("link3"), Pose::identity(), payload_inertia)
            .with_gravity(gravity_on_payload),
    )
    .unwrap();
    let r = 0.2;
    let verts = [
        Vector3::new(-1.0, -1.0 / 6f64.sqrt(), -1.0 / 3f64.sqrt()),
        Vector3::new(1.0, -1.0 / 6f64.sqrt(), -1.0 / 3f64.sqrt()),
        Vector3::new(0.0, -1.0 / 6f64.sqrt(), 2.0 / 3f64.sqrt()),
        Vector3::new(0.0, 3.0 / 6f64.sqrt(), 0.0),
    ];
    for (j, v) in verts.iter().enumerate() {
        b.add_frame(
            &format!("v{j}"),
            "link3",
            Pose::from_translation(Vector3::new(0.05, 0.1, 0.0) + v * r),
        )
        .unwrap();
        b.add_point_weight(&format!("v{j}"), weights[j]).unwrap();
    }
    b.build()
}

fn vec4() -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(-2.0..2.0f64, 4)
}

/// Right-hand side of Eq. (16): inverse dynamics + damping of the model holding `p`.
fn truth(
    model: &Model,
    q: &[f64],
    qd: &[f64],
    zeta: &[f64],
    zeta_dot: &[f64],
    f: Factorisation,
) -> DVector<f64> {
    let mut data = Data::new(model);
    let mut d = DVector::zeros(4);
    damping_force(model, qd, &mut d).unwrap();
    inverse_dynamics(model, &mut data, q, qd, zeta, zeta_dot, f).unwrap() + d
}

fn lhs(
    plant: &mut TreePlant,
    q: &[f64],
    qd: &[f64],
    zeta: &[f64],
    zeta_dot: &[f64],
    p: &[f64],
) -> DVector<f64> {
    let mut ff = DVector::zeros(4);
    let mut jp = DMatrix::zeros(plant.np(), 4);
    plant
        .evaluate(0.3, q, qd, zeta, zeta_dot, p, &mut ff, &mut jp)
        .unwrap();
    // feed-forward is J_p^T p + u_f; check the J_p part explicitly too
    let mut ff0 = DVector::zeros(4);
    plant
        .evaluate(
            0.3,
            q,
            qd,
            zeta,
            zeta_dot,
            &vec![0.0; p.len()],
            &mut ff0,
            &mut jp,
        )
        .unwrap();
    let via_jp = jp.transpose() * DVector::from_column_slice(p) + &ff0;
    assert!((&via_jp - &ff).amax() < 1e-12 * (1.0 + ff.amax()));
    ff
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, .. ProptestConfig::default() })]

    #[test]
    fn eq16_holds_for_every_block(q in vec4(), qd in vec4(), zeta in vec4(), zeta_dot in vec4(),
                                  pm in 0.5..5.0f64, phi in [0.01..0.5f64, 0.01..0.5f64, 0.01..0.5f64],
                                  c in [-1.0..2.0f64, -1.0..2.0f64, -1.0..2.0f64],
                                  rigid in prop::collection::vec(-0.5..0.5f64, 10),
                                  damp in [0.0..0.3f64, 0.0..0.3f64])
    {
        let ju = DMatrix::identity(4, 4);
        for f in [Factorisation::Christoffel, Factorisation::BodyJacobian] {
            // Paper body: mass at the payload origin, diagonal moments, tetrahedron weights.
            let known = arm(SpatialInertia::zero(), [0.0; 4], [0.01; 4], true);
            let payload = known.body_index("payload").unwrap();
            let vertices = [0, 1, 2, 3].map(|j| known.frame_index(&format!("v{j}")).unwrap());
            let mut plant = TreePlant::new(known.clone(), vec![ParameterBlock::PaperBody { name: "b".into(), body: payload, vertices }], CoriolisMode::Exact(f), ju.clone()).unwrap();
            let p = [pm, phi[0], phi[1], phi[2], c[0], c[1], c[2]];
            let inertia = SpatialInertia::from_parameters(&[pm, 0.0, 0.0, 0.0, phi[0], 0.0, phi[1], 0.0, 0.0, phi[2]]);
            let w = [c[0], c[1], c[2], pm - c[0] - c[1] - c[2]];
            let truth_model = arm(inertia, w, [0.01; 4], false);
            let a = lhs(&mut plant, &q, &qd, &zeta, &zeta_dot, &p);
            let b = truth(&truth_model, &q, &qd, &zeta, &zeta_dot, f);
            prop_assert!((&a - &b).amax() <= 1e-11 * (1.0 + b.amax()), "paper body {f:?}: {}", (&a - &b).amax());

            // Rigid body: ten standard parameters (gravity on).
            let mut rp = [0.0; 10];
            rp.copy_from_slice(&rigid);
            let mut plant = TreePlant::new(known.clone(), vec![ParameterBlock::RigidBody { name: "r".into(), body: payload }], CoriolisMode::Exact(f), ju.clone()).unwrap();
            let truth_model = arm(SpatialInertia::from_parameters(&rp), [0.0; 4], [0.01; 4], true);
            let a = lhs(&mut plant, &q, &qd, &zeta, &zeta_dot, &rp);
            let b = truth(&truth_model, &q, &qd, &zeta, &zeta_dot, f);
            prop_assert!((&a - &b).amax() <= 1e-11 * (1.0 + b.amax()), "rigid body {f:?}");

            // Joint damping of joints 1 and 3 (on top of the known 0.01).
            let mut plant = TreePlant::new(known.clone(), vec![ParameterBlock::JointDamping { name: "d".into(), coordinates: vec![1, 3] }], CoriolisMode::Exact(f), ju.clone()).unwrap();
            let truth_model = arm(SpatialInertia::zero(), [0.0; 4], [0.01, 0.01 + damp[0], 0.01, 0.01 + damp[1]], true);
            let a = lhs(&mut plant, &q, &qd, &zeta, &zeta_dot, &damp);
            let b = truth(&truth_model, &q, &qd, &zeta, &zeta_dot, f);
            prop_assert!((&a - &b).amax() <= 1e-11 * (1.0 + b.amax()), "damping {f:?}");
        }
    }
}

/// The BMFLC block adds `sum_i p_i sin(w_i t) + p_{i+eta} cos(w_i t)` to its channel, and the
/// reference variant (no time) adds `sum p_{i+eta}`.
#[test]
fn bmflc_regressor_is_the_fourier_series() {
    let known = arm(SpatialInertia::zero(), [0.0; 4], [0.0; 4], true);
    let w = vec![
        2.0 * std::f64::consts::PI * 3.0,
        2.0 * std::f64::consts::PI * 4.5,
    ];
    let p = [0.1, -0.2, 0.3, 0.05, 1.0, 2.0, 3.0, 4.0];
    let t = 0.3;
    for time in [true, false] {
        let block = ParameterBlock::Bmflc {
            name: "t".into(),
            coordinates: vec![0, 2],
            frequencies: w.clone(),
            time_in_regressor: time,
        };
        let mut plant = TreePlant::new(
            known.clone(),
            vec![block],
            CoriolisMode::Exact(Factorisation::Christoffel),
            DMatrix::identity(4, 4),
        )
        .unwrap();
        let z = [0.0; 4];
        let mut ff = DVector::zeros(4);
        let mut ff0 = DVector::zeros(4);
        let mut jp = DMatrix::zeros(8, 4);
        plant
            .evaluate(t, &z, &z, &z, &z, &p, &mut ff, &mut jp)
            .unwrap();
        plant
            .evaluate(t, &z, &z, &z, &z, &[0.0; 8], &mut ff0, &mut jp)
            .unwrap();
        let tt = if time { t } else { 0.0 };
        let series = |o: usize| {
            p[o] * (w[0] * tt).sin()
                + p[o + 1] * (w[1] * tt).sin()
                + p[o + 2] * (w[0] * tt).cos()
                + p[o + 3] * (w[1] * tt).cos()
        };
        assert!((ff[0] - ff0[0] - series(0)).abs() < 1e-14);
        assert!((ff[2] - ff0[2] - series(4)).abs() < 1e-14);
        assert!((ff[1] - ff0[1]).abs() < 1e-14 && (ff[3] - ff0[3]).abs() < 1e-14);
    }
}
