//! The controller stage on a closed chain (the wrist exoskeleton's scenario fig6abc): after
//! a control step its reduced plant holds `T(q)` and `Tdot(q, T qdot_r)` equal to the
//! dynamics crate's `tangent_basis_derivative` on the controller's model, `qdot = T qdot_r`
//! reproduces the consistent full velocity, and the reduced motor Jacobian is `J_motor T`;
//! the IO-RAC gain `c1 R^-1` at the zero pose is the one of docs/models/tawe.md.

use std::path::PathBuf;

use iorac_control::{AnyPlant, PlantModel, Reference};
use iorac_dynamics::{tangent_basis_derivative, ReducedData};
use iorac_sim::control_stage::{ControlStage, Sensed};
use iorac_sim::scenario::load;
use iorac_sim::sim_plant::SimulatedPlant;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

#[test]
fn controller_map_and_rate_match_the_dynamics_crate() {
    let d = load(&root().join("scenarios/fig6abc.toml"), None).unwrap();
    let closure = d.controller.closure.as_ref().expect("closed chain");
    let model = &d.controller.model;
    let mut rd = ReducedData::new(model, &closure.reduction);
    let mut plant = SimulatedPlant::new(&d.plant, &d.controller.controlled);
    let mut stage = ControlStage::new(&d, 0, None).unwrap();
    let w1 = model.coordinate_index("w1").unwrap();
    let w2 = model.coordinate_index("w2").unwrap();
    for (k, (qr, qdr)) in [
        ([0.1, -0.3], [0.8, -1.5]),
        ([-0.35, 0.6], [-1.2, 2.5]),
        ([0.2, 0.75], [0.3, 0.1]),
    ]
    .iter()
    .enumerate()
    {
        let (q, qdot) = plant.consistent_state(qr, qdr).unwrap();
        let t = 0.004 * k as f64;
        let sensed = Sensed {
            t,
            measured_at: t,
            q: &q,
            qdot: &qdot,
            constraint_residual: None,
        };
        let reference = Reference {
            r: qr,
            rdot: &[0.0; 2],
            rddot: &[0.0; 2],
        };
        stage.step(&sensed, None, &reference).unwrap();
        let AnyPlant::Reduced(reduced) = stage.controller().plant() else {
            panic!("a closed chain has a reduced plant view");
        };
        let t_dot = tangent_basis_derivative(model, &closure.reduction, &mut rd, &q, &qdot)
            .unwrap()
            .clone();
        let t = rd.tangent_basis();
        let dt = (reduced.constraint_map() - t).amax();
        let dtd = (reduced.constraint_map_rate() - &t_dot).amax();
        assert!(dt < 1e-14, "T differs by {dt:e}");
        assert!(
            dtd < 1e-12 * (1.0 + t_dot.amax()),
            "Tdot differs by {dtd:e}"
        );
        let v = reduced.full_velocity();
        for i in 0..q.len() {
            assert!((v[i] - qdot[i]).abs() < 1e-12, "qdot[{i}]");
        }
        let ju = reduced.input_jacobian();
        for c in 0..2 {
            assert!((ju[(0, c)] - t[(w1, c)]).abs() < 1e-15);
            assert!((ju[(1, c)] - t[(w2, c)]).abs() < 1e-15);
        }
    }
}

#[test]
fn feedback_gain_at_the_zero_pose_matches_the_reference() {
    // docs/models/tawe.md (controller settings): c1 R^-1 ≈ [[0.663, 0.050], [0.050, 0.750]].
    let d = load(&root().join("scenarios/fig6abc.toml"), None).unwrap();
    let stage = ControlStage::new(&d, 0, None).unwrap();
    let c = stage.controller();
    let g = c.r_inverse() * c.gains().c1;
    let expected = [[0.663, 0.050], [0.050, 0.750]];
    for i in 0..2 {
        for j in 0..2 {
            assert!((g[(i, j)] - expected[i][j]).abs() < 5e-4, "c1 R^-1 = {g}");
        }
    }
}

#[test]
fn both_exact_factorisations_run_on_a_closed_chain() {
    // The factorisation setting means the same for trees and closed chains: the reduced
    // plant is built on the full model in the chosen factorisation (the authors' form is an
    // error for closed chains, see closed_chain_errors.rs).
    let path = root().join("scenarios/fig6abc.toml");
    let rms = |factorisation: &str| {
        let text = std::fs::read_to_string(&path)
            .unwrap()
            .replace("duration_s = 60.0", "duration_s = 6.0")
            .replace(
                "windows = [[0.0, 10.0], [10.0, 60.0]]",
                "windows = [[3.0, 6.0]]",
            )
            .replace(
                "factorisation = \"christoffel\"",
                &format!("factorisation = \"{factorisation}\""),
            );
        let file = iorac_sim::scenario::parse(&text, "fig6abc.toml").unwrap();
        let d = iorac_sim::scenario::compile(file, &path, &text, None).unwrap();
        let runs = iorac_sim::runner::run_all(
            &d,
            1,
            &iorac_sim::warmup::WarmupCache::new(),
            &|_, _, _| {},
        )
        .unwrap();
        iorac_sim::analysis::generic_merit(&d, &runs)
            .unwrap()
            .variants[0]
            .tracking[0]
            .rms_rad
            .clone()
    };
    let (a, b) = (rms("christoffel"), rms("body_jacobian"));
    println!("RMS eps on [3, 6] s: christoffel {a:?}, body_jacobian {b:?}");
    for j in 0..2 {
        assert!(a[j] < 0.01 && b[j] < 0.01);
        assert!((a[j] / b[j] - 1.0).abs() < 0.2, "{a:?} vs {b:?}");
    }
}
