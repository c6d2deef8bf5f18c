//! A whole-body human model (tests/data/human_body.urdf, written by human_body.py: 41
//! revolute joints in a tree, massless intermediate links for the multi-axis joints, marker
//! frames on fixed joints, the pelvis fixed to the world) loads, and its dynamics pass the
//! oracles: M from unit accelerations, the Christoffel C from unit-velocity inverse
//! dynamics, Mdot - 2C skew, Y pi = tau, and the merged model equals the unmerged one.

mod common;

use common::{christoffel_by_unit_velocities, max_abs};
use iorac_dynamics::*;
use nalgebra::DVector;

fn human() -> (Model, Model) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/human_body.urdf");
    let merged = model_from_urdf_file(&path).unwrap();
    let options = UrdfOptions {
        merge_fixed_links: false,
        ..UrdfOptions::default()
    };
    (merged, load_urdf_file(&path, &options).unwrap().model)
}

/// A deterministic state with every entry in [-1, 1].
fn state(n: usize, seed: f64) -> Vec<f64> {
    (0..n).map(|i| ((i as f64 + 1.0) * seed).sin()).collect()
}

#[test]
fn whole_body_tree_loads_with_massless_intermediate_links() {
    let (model, unmerged) = human();
    assert_eq!(model.nq(), 41);
    assert_eq!(model.nbodies(), 41, "one body per moving joint");
    assert_eq!(unmerged.nbodies(), 47);
    let merged: Vec<&str> = model
        .merged_links()
        .iter()
        .map(|l| l.name.as_str())
        .collect();
    assert_eq!(
        merged,
        [
            "pelvis",
            "head_marker",
            "right_hand_marker",
            "left_hand_marker",
            "right_heel_marker",
            "left_heel_marker"
        ]
    );
    // the pelvis is fixed in the world: a world frame, its children hang from the world
    let pelvis = model.frame_index("pelvis").unwrap();
    assert_eq!(model.frames()[pelvis].body, None);
    let massless = model
        .bodies()
        .iter()
        .filter(|b| b.inertia.is_zero())
        .count();
    assert_eq!(massless, 20, "intermediate links of the multi-axis joints");
    // a branching tree: the thorax carries the neck and both arms
    let thorax = model.body_index("thorax").unwrap();
    let children = model
        .bodies()
        .iter()
        .filter(|b| b.parent == Some(thorax))
        .count();
    assert_eq!(children, 3);
}

#[test]
fn whole_body_dynamics_pass_the_oracles() {
    let (model, unmerged) = human();
    let n = model.nq();
    let mut data = Data::new(&model);
    let mut du = Data::new(&unmerged);
    for seed in [0.37, 1.91] {
        let (q, qd, v, a) = (
            state(n, seed),
            state(n, seed * 1.3),
            state(n, seed * 0.7),
            state(n, seed * 2.1),
        );
        let m = inertia_matrix(&model, &mut data, &q).unwrap().clone();
        let scale = 1.0 + max_abs(&m);
        assert!(m.clone().symmetric_eigen().eigenvalues.min() > 0.0);
        let mu = inertia_matrix(&unmerged, &mut du, &q).unwrap().clone();
        assert!(max_abs(&(&m - &mu)) <= 1e-12 * scale);
        let g = generalized_gravity(&model, &mut data, &q).unwrap().clone();
        let zero = vec![0.0; n];
        let unit = |j: usize| {
            let mut e = vec![0.0; n];
            e[j] = 1.0;
            e
        };
        for j in 0..n {
            let tau = inverse_dynamics(
                &model,
                &mut data,
                &q,
                &zero,
                &zero,
                &unit(j),
                Factorisation::Christoffel,
            )
            .unwrap()
            .clone();
            assert!((tau - &g - m.column(j)).amax() <= 1e-12 * scale);
        }
        let built = christoffel_by_unit_velocities(&model, &mut data, &q, &qd);
        let c = coriolis_matrix(&model, &mut data, &q, &qd, Factorisation::Christoffel)
            .unwrap()
            .clone();
        assert!(
            max_abs(&(&c - &built)) <= 1e-11 * (1.0 + max_abs(&c)),
            "{}",
            max_abs(&(&c - &built))
        );
        let cu = coriolis_matrix(&unmerged, &mut du, &q, &qd, Factorisation::Christoffel)
            .unwrap()
            .clone();
        assert!(max_abs(&(&c - &cu)) <= 1e-12 * (1.0 + max_abs(&c)));
        // Mdot - 2C skew (central differences, step 1e-6, tolerance 1e-7 |M|)
        let h = 1e-6;
        let qp: Vec<f64> = (0..n).map(|i| q[i] + h * qd[i]).collect();
        let qm: Vec<f64> = (0..n).map(|i| q[i] - h * qd[i]).collect();
        let mdot = (inertia_matrix(&model, &mut data, &qp).unwrap().clone()
            - inertia_matrix(&model, &mut data, &qm).unwrap())
            / (2.0 * h);
        for f in [Factorisation::Christoffel, Factorisation::BodyJacobian] {
            let c = coriolis_matrix(&model, &mut data, &q, &qd, f)
                .unwrap()
                .clone();
            let skew = &mdot - &c * 2.0;
            assert!(
                max_abs(&(&skew + skew.transpose())) <= 1e-7 * scale,
                "{f:?}"
            );
            let pi = DVector::from_vec(model.parameters());
            let tau = inverse_dynamics(&model, &mut data, &q, &qd, &v, &a, f)
                .unwrap()
                .clone();
            let y = regressor(&model, &mut data, &q, &qd, &v, &a, f)
                .unwrap()
                .clone();
            assert!(
                (&y * pi - &tau).amax() <= 1e-12 * (1.0 + tau.amax()),
                "{f:?}"
            );
        }
    }
}
