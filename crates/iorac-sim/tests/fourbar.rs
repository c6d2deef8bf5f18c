//! A closed chain that is not the wrist exoskeleton, from data files alone: the planar
//! four-bar of `models/fourbar` with the scenario `scenarios/examples/fourbar.toml` (one motor
//! on the crank, the coupler's ten inertial parameters unknown with a zero nominal). The
//! scenario compiles, IO-RAC runs on the reduced chain with the loop
//! closed, and paper Eq. (16) holds on its reduced model: with `p = p_true` the controller's
//! feed-forward `J_p,r^T p + u_f,r` equals `M_r ζ̇ + C_r ζ + h_r` of the plant, computed by
//! the dynamics crate's reduction (another code path), at random consistent states.

use std::path::PathBuf;

use iorac_control::{CoriolisMode, PlantModel, ReducedPlant, TreePlant};
use iorac_dynamics::{reduced_dynamics, Factorisation, ReducedData};
use iorac_sim::analysis::generic_merit;
use iorac_sim::runner::run_all;
use iorac_sim::scenario::load;
use iorac_sim::sim_plant::SimulatedPlant;
use iorac_sim::warmup::WarmupCache;
use nalgebra::{DMatrix, DVector};

fn scenario() -> iorac_sim::scenario::RunDescription {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/examples/fourbar.toml");
    load(&path, None).expect("the four-bar scenario compiles from its files")
}

#[test]
fn iorac_runs_on_the_four_bar_with_the_loop_closed() {
    let d = scenario();
    assert_eq!(d.controlled_names(), ["crank_joint"]);
    assert_eq!(d.controller.np(), 10);
    // p_true of the coupler block: the plant's coupler (the nominal is zero)
    assert!((d.controller.p_true[0] - 0.8).abs() < 1e-15);
    let runs = run_all(&d, 1, &WarmupCache::new(), &|_, _, _| {}).unwrap();
    let m = generic_merit(&d, &runs).unwrap();
    let v = &m.variants[0];
    let residual = v.residual.as_ref().unwrap();
    println!(
        "four-bar: RMS eps {:?} on {:?}; max residual {:.2e}; |p error| {:?}",
        v.tracking.iter().map(|w| w.rms_rad[0]).collect::<Vec<_>>(),
        v.tracking.iter().map(|w| w.window_s).collect::<Vec<_>>(),
        residual.max,
        v.parameters
            .as_ref()
            .map(|p| (p.initial_norm, p.final_norm))
    );
    assert!(residual.max < 1e-8, "{}", residual.max);
    let (early, late) = (v.tracking[0].rms_rad[0], v.tracking[1].rms_rad[0]);
    assert!(late < 0.6 * early, "{early} -> {late}");
    let p = v.parameters.as_ref().unwrap();
    assert!(p.final_norm < p.initial_norm);
}

#[test]
fn eq16_holds_on_the_reduced_four_bar() {
    let d = scenario();
    let c = &d.controller;
    let closure = c.closure.as_ref().unwrap();
    let n = c.model.nq();
    for factorisation in [Factorisation::Christoffel, Factorisation::BodyJacobian] {
        let full = TreePlant::new(
            c.model.clone(),
            c.blocks.clone(),
            CoriolisMode::Exact(factorisation),
            DMatrix::identity(n, n),
        )
        .unwrap();
        let mut view = ReducedPlant::new(full, c.controlled.clone(), 1).unwrap();
        let mut plant = SimulatedPlant::new(&d.plant, &c.controlled);
        let truth = &d.plant.closure.as_ref().unwrap().reduction;
        let mut rd_plant = ReducedData::new(&d.plant.model, truth);
        let mut rd = ReducedData::new(&c.model, &closure.reduction);
        let mut worst: f64 = 0.0;
        for (k, (q1, qd1, z, zd)) in [
            (0.3, -0.8, 0.4, 1.1),
            (-1.2, 1.5, -0.7, 0.2),
            (2.4, 0.1, 1.3, -2.0),
            (0.0, 2.2, 0.9, 0.5),
        ]
        .into_iter()
        .enumerate()
        {
            let (q, qdot) = plant.consistent_state(&[q1], &[qd1]).unwrap();
            let t = iorac_dynamics::tangent_basis_derivative(
                &c.model,
                &closure.reduction,
                &mut rd,
                &q,
                &qdot,
            )
            .unwrap()
            .clone();
            let tm = rd.tangent_basis().clone();
            view.set_state(&q, &tm, &t, &d.plant.motor_jacobian)
                .unwrap();
            let mut ff = DVector::zeros(1);
            let mut jp = DMatrix::zeros(c.np(), 1);
            view.evaluate(
                0.1 * k as f64,
                &[q1],
                &[qd1],
                &[z],
                &[zd],
                &c.p_true,
                &mut ff,
                &mut jp,
            )
            .unwrap();
            let r = reduced_dynamics(
                &d.plant.model,
                truth,
                &mut rd_plant,
                &q,
                &qdot,
                factorisation,
            )
            .unwrap();
            let rhs = r.mass()[(0, 0)] * zd + r.coriolis()[(0, 0)] * z + r.h()[0];
            let err = (ff[0] - rhs).abs() / (1.0 + rhs.abs());
            worst = worst.max(err);
        }
        println!(
            "{factorisation:?}: Eq. 16 on the reduced four-bar, worst relative error {worst:.2e}"
        );
        assert!(worst < 1e-12, "{factorisation:?}: {worst:e}");
    }
}
