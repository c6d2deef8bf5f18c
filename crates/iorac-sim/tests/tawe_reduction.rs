//! The TAWE controller's constraint map (spec tawe.md §9): after a control step its reduced
//! plant holds `T(q)` and `Tdot(q, T qdot_r)` equal to the dynamics crate's
//! `tangent_basis_derivative` on the controller model, and the reduced motor Jacobian
//! `J_motor T`.

use std::path::PathBuf;

use iorac_control::PlantModel;
use iorac_dynamics::model_file::load_constrained_model_file;
use iorac_dynamics::{tangent_basis_derivative, ReducedData};
use iorac_sim::tawe::run::control_instant;
use iorac_sim::tawe::TaweScenario;

#[test]
fn controller_map_and_rate_match_the_dynamics_crate() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mut sc = TaweScenario::load(&root.join("scenarios/fig6abc.toml"), None).unwrap();
    let cm = load_constrained_model_file(&root.join("models/tawe/controller.toml")).unwrap();
    let reduction = cm.reduction().unwrap();
    let mut rd = ReducedData::new(&cm.model, &reduction);
    let (q0, _) = sc.plant.consistent_state(&[0.0, 0.0], &[0.0, 0.0]).unwrap();
    let mut instant = control_instant(&sc, None, &q0).unwrap();
    let w1 = cm.model.coordinate_index("w1").unwrap();
    let w2 = cm.model.coordinate_index("w2").unwrap();
    for (k, (qr, qdr)) in [
        ([0.1, -0.3], [0.8, -1.5]),
        ([-0.35, 0.6], [-1.2, 2.5]),
        ([0.2, 0.75], [0.3, 0.1]),
    ]
    .iter()
    .enumerate()
    {
        let (q, qdot) = sc.plant.consistent_state(qr, qdr).unwrap();
        instant
            .step(
                0.004 * k as f64,
                &q,
                &qdot,
                None,
                qr,
                &[0.0; 2],
                &[0.0; 2],
                0.004,
            )
            .unwrap();
        let plant = instant.controller().controller().plant();
        let t_dot = tangent_basis_derivative(&cm.model, &reduction, &mut rd, &q, &qdot)
            .unwrap()
            .clone();
        let t = rd.tangent_basis();
        let dt = (plant.constraint_map() - t).amax();
        let dtd = (plant.constraint_map_rate() - &t_dot).amax();
        assert!(dt < 1e-14, "T differs by {dt:e}");
        assert!(
            dtd < 1e-12 * (1.0 + t_dot.amax()),
            "Tdot differs by {dtd:e}"
        );
        // qdot = T qdot_r reproduces the consistent full velocity
        let v = plant.full_velocity();
        for i in 0..q.len() {
            assert!((v[i] - qdot[i]).abs() < 1e-12, "qdot[{i}]");
        }
        let ju = plant.input_jacobian();
        for c in 0..2 {
            assert!((ju[(0, c)] - t[(w1, c)]).abs() < 1e-15);
            assert!((ju[(1, c)] - t[(w2, c)]).abs() < 1e-15);
        }
    }
}
