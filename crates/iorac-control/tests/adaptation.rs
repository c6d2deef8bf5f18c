//! The adaptation options: projection and the natural law keep every block physical at every
//! step under aggressive gains and noisy inputs; the natural law's Bregman Lyapunov term
//! changes exactly as its three-point identity says; sigma-modification bounds the estimate
//! under a persistent disturbance where the plain law drifts; the dead zone freezes the update
//! for small xi; the e-modification's leakage scales with |xi|; anti-windup; option errors.

mod common;

use common::*;
use iorac_control::adaptation::{Adaptation, AdaptationConfig, AntiWindup, BlockLaw, Leakage};
use iorac_control::natural::{bregman_divergence, natural_step};
use iorac_control::pseudo_inertia::{parameters_of_pseudo_inertia, pseudo_inertia};
use iorac_control::{
    Controller, Ellipsoid, Feedback, Gains, MassRegion, ParameterBlock, ParameterSet, PhysicalSet,
    TreePlant,
};
use nalgebra::{DMatrix, DVector, Matrix4, Vector4};

fn gains(np: usize, gamma: f64) -> Gains {
    common::gains(4, 2.0, DMatrix::identity(np, np) * gamma)
}

fn tool_region() -> PhysicalSet {
    PhysicalSet::RigidBody {
        minimum_mass: 0.2,
        centre_of_mass: None,
        mass_region: Some(MassRegion::Ellipsoid(Ellipsoid {
            centre: [0.0, 0.05, 0.0],
            semi_axes: [0.1, 0.15, 0.1],
        })),
    }
}

/// A controller on the arm with the given blocks and laws, started at `p0`.
fn controller(
    blocks: Vec<ParameterBlock>,
    laws: Vec<BlockLaw>,
    p0: &[f64],
    gamma: f64,
) -> Controller<TreePlant> {
    let model = arm();
    let np: usize = blocks.iter().map(|b| b.len()).sum();
    let plant = common::plant_view(&model, &blocks);
    Controller::new(plant, gains(np, gamma), Feedback::IoRac, p0, vec![true; np])
        .unwrap()
        .with_adaptation(
            &model,
            &blocks,
            AdaptationConfig {
                laws,
                ..AdaptationConfig::default()
            },
        )
        .unwrap()
}

/// A tool of point masses inside the ellipsoid of `tool_region`.
fn valid_tool() -> [f64; 10] {
    let mut j = Matrix4::zeros();
    for (x, m) in [
        ([0.05, 0.1, 0.02], 0.4),
        ([-0.04, 0.0, -0.03], 0.3),
        ([0.0, 0.12, 0.05], 0.3),
        ([0.02, 0.04, -0.05], 0.2),
        ([-0.03, 0.1, 0.0], 0.2),
    ] {
        let v = Vector4::new(x[0], x[1], x[2], 1.0);
        j += v * v.transpose() * m;
    }
    parameters_of_pseudo_inertia(&j)
}

#[test]
fn projection_keeps_every_block_physical_at_every_step_with_aggressive_gains_and_noise() {
    let model = arm();
    let blocks = vec![
        paper_block(&model),
        rigid_block(&model),
        damping_block(),
        bmflc_block(),
    ];
    let n_tremor = blocks[3].len();
    let sets = vec![
        paper_set(),
        tool_region(),
        PhysicalSet::Damping {
            maximum: Some(vec![1.0; 4]),
        },
        PhysicalSet::Box {
            lower: vec![-0.5; n_tremor],
            upper: vec![0.5; n_tremor],
        },
    ];
    let laws = sets.iter().cloned().map(BlockLaw::Projection).collect();
    let np: usize = blocks.iter().map(|b| b.len()).sum();
    let mut p0 = vec![0.0; np];
    p0[7..17].copy_from_slice(&valid_tool());
    let mut c = controller(blocks.clone(), laws, &p0, 50.0);
    let set = ParameterSet::new(&model, &blocks, &sets).unwrap();
    assert!(
        set.contains(c.p_hat().as_slice()),
        "initial estimate projected"
    );
    let mut rng = Rng::new(99);
    for k in 0..3000 {
        let t = 0.004 * k as f64;
        let q: Vec<f64> = (0..4).map(|_| rng.range(-1.5, 1.5)).collect();
        let qd: Vec<f64> = (0..4).map(|_| 3.0 * rng.normal()).collect();
        let r = [0.0; 4];
        let rd: Vec<f64> = (0..4).map(|_| rng.normal()).collect();
        let rdd: Vec<f64> = (0..4).map(|_| 5.0 * rng.normal()).collect();
        c.step(t, &q, &qd, &r, &rd, &rdd, 0.004).unwrap();
        let p = c.p_hat().as_slice();
        assert!(set.contains(p), "step {k}: {:?}", set.violations(p));
    }
    let stats = c.adaptation().projection_statistics();
    println!("projection moves per block: {:?}", stats);
    for (b, s) in blocks.iter().zip(stats) {
        assert!(
            s.moved_steps > 100,
            "block {} was hardly projected",
            b.name()
        );
        assert_eq!(s.failures, 0, "block {}", b.name());
    }
}

#[test]
fn the_natural_law_keeps_the_pseudo_inertia_positive_definite_with_aggressive_gains() {
    let model = arm();
    let blocks = vec![rigid_block(&model)];
    let p0 = valid_tool();
    let mut c = controller(blocks, vec![BlockLaw::Natural { gain: 2000.0 }], &p0, 1.0);
    let mut rng = Rng::new(5);
    for k in 0..3000 {
        let q: Vec<f64> = (0..4).map(|_| rng.range(-1.5, 1.5)).collect();
        let qd: Vec<f64> = (0..4).map(|_| 3.0 * rng.normal()).collect();
        let rdd: Vec<f64> = (0..4).map(|_| 5.0 * rng.normal()).collect();
        c.step(0.004 * k as f64, &q, &qd, &[0.0; 4], &[0.0; 4], &rdd, 0.004)
            .unwrap();
        let mut p = [0.0; 10];
        p.copy_from_slice(c.p_hat().as_slice());
        assert!(
            pseudo_inertia(&p).cholesky().is_some(),
            "step {k}: J not positive definite"
        );
    }
    let (_, stats) = c.adaptation().natural_statistics().next().unwrap();
    println!("natural law: {stats:?}");
    // with this gain the estimate is driven towards singular pseudo-inertias: steps are
    // halved, and where even 2^-40 of a step leaves the cone at round-off the step is
    // skipped (the designed fallback: the estimate stays physical)
    assert!(
        stats.reduced_steps > 0,
        "the gain should force step reductions"
    );
    assert!(stats.skipped_steps < 3000 / 4);
}

#[test]
fn the_natural_step_changes_the_bregman_term_by_its_three_point_identity() {
    // D(p | x') - D(p | x) = -T gamma (x - p)^T g + D(x | x') for the mirror step
    // grad phi(x') = grad phi(x) - T gamma g (exactly, when no halving occurs)
    let mut rng = Rng::new(8);
    for case in 0..50 {
        let truth = valid_tool();
        let mut x = truth;
        for v in x.iter_mut() {
            *v += 1e-5 * rng.normal();
        }
        assert!(pseudo_inertia(&x).cholesky().is_some());
        let g: [f64; 10] = std::array::from_fn(|_| rng.normal());
        let (gain, period) = (0.5, 0.004);
        let mut next = x;
        let reduced = natural_step(&mut next, &g, gain, period, 0.0, None).unwrap();
        assert!(!reduced);
        let before = bregman_divergence(&truth, &x).unwrap();
        let after = bregman_divergence(&truth, &next).unwrap();
        let cross: f64 = (0..10).map(|k| (x[k] - truth[k]) * g[k]).sum();
        let predicted = -period * gain * cross + bregman_divergence(&x, &next).unwrap();
        let scale = before.abs() + after.abs() + (period * gain * cross).abs();
        assert!(
            ((after - before) - predicted).abs() <= 1e-9 * scale,
            "case {case}: change {} vs identity {predicted}",
            after - before
        );
    }
}

/// A plain `Adaptation` over the damping block of the arm (four parameters, diagonal Gamma^-1).
fn damping_adaptation(config: AdaptationConfig, p0: &mut [f64]) -> Adaptation {
    let model = arm();
    Adaptation::new(
        &model,
        &[damping_block()],
        &DMatrix::from_diagonal(&DVector::from_column_slice(&[1.0, 2.0, 0.5, 4.0])),
        &[true; 4],
        p0,
        4,
        config,
    )
    .unwrap()
}

#[test]
fn sigma_modification_bounds_the_estimate_under_a_persistent_disturbance() {
    // a disturbance that holds xi away from zero with a constant regressor: the plain law
    // integrates -Gamma^-1 J_p xi without bound; with leakage the estimate stays within
    // |p_hat - p_0| <= |Gamma^-1 J_p xi| / sigma entry by entry (diagonal Gamma^-1)
    let jp = DMatrix::from_fn(4, 4, |r, c| if r == c { 0.8 } else { 0.1 * (r + c) as f64 });
    let xi = DVector::from_column_slice(&[0.3, -0.2, 0.1, 0.25]);
    let sigma = 0.05;
    let gamma_inv = [1.0, 2.0, 0.5, 4.0];
    let drive = &jp * &xi;
    let bound: Vec<f64> = (0..4)
        .map(|i| (gamma_inv[i] * drive[i]).abs() / sigma)
        .collect();
    let mut p0 = [0.1; 4];
    let mut plain = damping_adaptation(AdaptationConfig::default(), &mut p0.clone());
    let mut leaky = damping_adaptation(
        AdaptationConfig {
            leakage: Leakage::Sigma { sigma },
            ..AdaptationConfig::default()
        },
        &mut p0,
    );
    let mut p_plain = DVector::from_column_slice(&p0);
    let mut p_leaky = DVector::from_column_slice(&p0);
    let period = 0.004;
    let mut plain_exceeded = false;
    for _ in 0..100_000 {
        plain.update(&mut p_plain, &jp, &xi, period, None);
        leaky.update(&mut p_leaky, &jp, &xi, period, None);
        for i in 0..4 {
            assert!(
                (p_leaky[i] - p0[i]).abs() <= bound[i],
                "sigma-modified estimate {i} left its bound"
            );
            plain_exceeded |= (p_plain[i] - p0[i]).abs() > bound[i];
        }
    }
    assert!(
        plain_exceeded,
        "the plain law should drift beyond the bound"
    );
    // and it approaches p_0 - Gamma^-1 J_p xi / sigma as the Euler recursion says:
    // p_N - rest = (1 - T sigma)^N (p_0 - rest)
    let contraction = (1.0 - period * sigma).powi(100_000);
    for i in 0..4 {
        let rest = p0[i] - gamma_inv[i] * drive[i] / sigma;
        let expected = rest + contraction * (p0[i] - rest);
        assert!(
            (p_leaky[i] - expected).abs() <= 1e-12 * rest.abs(),
            "{i}: {} vs {expected}",
            p_leaky[i]
        );
    }
}

#[test]
fn the_dead_zone_freezes_the_update_for_small_xi_and_scales_it_outside() {
    let delta = 0.05;
    let mut p0 = [0.2, 0.1, 0.3, 0.05];
    let mut zone = damping_adaptation(
        AdaptationConfig {
            dead_zone: Some(delta),
            ..AdaptationConfig::default()
        },
        &mut p0,
    );
    let mut plain = damping_adaptation(AdaptationConfig::default(), &mut p0.clone());
    let jp = DMatrix::from_fn(4, 4, |r, c| 0.3 + 0.1 * r as f64 - 0.05 * c as f64);
    // inside: |xi| < delta
    let small = DVector::from_column_slice(&[0.03, -0.02, 0.02, 0.0183]);
    assert!(small.norm() < delta);
    let mut p = DVector::from_column_slice(&p0);
    zone.update(&mut p, &jp, &small, 0.004, None);
    assert_eq!(p.as_slice(), &p0, "frozen inside the dead zone");
    assert_eq!(zone.statistics().dead_zone_steps, 1);
    // outside: the change is (1 - delta / |xi|) times the plain change
    let large = DVector::from_column_slice(&[0.3, -0.2, 0.1, 0.25]);
    let mut p_zone = DVector::from_column_slice(&p0);
    let mut p_plain = DVector::from_column_slice(&p0);
    zone.update(&mut p_zone, &jp, &large, 0.004, None);
    plain.update(&mut p_plain, &jp, &large, 0.004, None);
    let factor = 1.0 - delta / large.norm();
    for i in 0..4 {
        let expected = factor * (p_plain[i] - p0[i]);
        assert!(
            ((p_zone[i] - p0[i]) - expected).abs() <= 1e-15,
            "{i}: {} vs {expected}",
            p_zone[i] - p0[i]
        );
    }
}

#[test]
fn the_e_modification_leakage_scales_with_the_norm_of_xi() {
    let nu = 0.2;
    let prior = vec![0.5, 0.5, 0.5, 0.5];
    let mut p0 = [0.2, 0.1, 0.3, 0.05];
    let mut e = damping_adaptation(
        AdaptationConfig {
            leakage: Leakage::E { nu },
            prior: Some(prior.clone()),
            ..AdaptationConfig::default()
        },
        &mut p0,
    );
    // a zero regressor isolates the leakage: change = -T nu |xi| (p_hat - p_0)
    let jp = DMatrix::zeros(4, 4);
    let period = 0.004;
    let change = |e: &mut Adaptation, xi: &[f64]| {
        let mut p = DVector::from_column_slice(&p0);
        e.update(&mut p, &jp, &DVector::from_column_slice(xi), period, None);
        p - DVector::from_column_slice(&p0)
    };
    let none = change(&mut e, &[0.0; 4]);
    assert!(none.iter().all(|v| *v == 0.0), "no leakage at xi = 0");
    let xi = [0.3, -0.4, 0.0, 0.0]; // |xi| = 0.5
    let once = change(&mut e, &xi);
    let twice = change(&mut e, &xi.map(|v| 2.0 * v));
    // (round-off of p_hat - p_0 at |p_hat| <= 0.5: 2 eps 0.5)
    let round_off = f64::EPSILON;
    for i in 0..4 {
        let expected = -period * nu * 0.5 * (p0[i] - prior[i]);
        assert!((once[i] - expected).abs() <= round_off, "{i}");
        assert!((twice[i] - 2.0 * once[i]).abs() <= 2.0 * round_off, "{i}");
    }
}

#[test]
fn anti_windup_pauses_or_drops_the_limited_joints() {
    let jp = DMatrix::from_fn(4, 4, |r, c| 0.3 + 0.1 * r as f64 - 0.05 * c as f64);
    let xi = DVector::from_column_slice(&[0.3, -0.2, 0.1, 0.25]);
    let limited = [false, true, false, false];
    let mut p0 = [0.2, 0.1, 0.3, 0.05];
    let mut pause = damping_adaptation(
        AdaptationConfig {
            anti_windup: AntiWindup::Pause,
            ..AdaptationConfig::default()
        },
        &mut p0,
    );
    let mut p = DVector::from_column_slice(&p0);
    pause.update(&mut p, &jp, &xi, 0.004, Some(&limited));
    assert_eq!(p.as_slice(), &p0);
    assert_eq!(pause.statistics().paused_steps, 1);
    pause.update(&mut p, &jp, &xi, 0.004, Some(&[false; 4]));
    assert_ne!(p.as_slice(), &p0, "adapts when nothing is limited");
    let mut exclude = damping_adaptation(
        AdaptationConfig {
            anti_windup: AntiWindup::ExcludeLimitedJoints,
            ..AdaptationConfig::default()
        },
        &mut p0,
    );
    let mut plain = damping_adaptation(AdaptationConfig::default(), &mut p0.clone());
    let mut a = DVector::from_column_slice(&p0);
    let mut b = DVector::from_column_slice(&p0);
    exclude.update(&mut a, &jp, &xi, 0.004, Some(&limited));
    let mut xi_without = xi.clone();
    xi_without[1] = 0.0;
    plain.update(&mut b, &jp, &xi_without, 0.004, None);
    assert_eq!(a, b);
}

#[test]
fn the_default_options_reproduce_the_plain_law_bit_for_bit() {
    let model = arm();
    let blocks = vec![paper_block(&model), damping_block(), bmflc_block()];
    let np: usize = blocks.iter().map(|b| b.len()).sum();
    let plant = common::plant_view(&model, &blocks);
    let mut g = gains(np, 1.0);
    g.gamma_inv = DMatrix::from_fn(np, np, |r, c| {
        if r == c {
            1.0 + 0.1 * r as f64
        } else if (r as i64 - c as i64).abs() == 1 {
            0.05
        } else {
            0.0
        }
    });
    let p0 = vec![0.1; np];
    let mut legacy = Controller::new(
        plant.clone(),
        g.clone(),
        Feedback::IoRac,
        &p0,
        vec![true; np],
    )
    .unwrap();
    let mut with = Controller::new(plant, g, Feedback::IoRac, &p0, vec![true; np])
        .unwrap()
        .with_adaptation(&model, &blocks, AdaptationConfig::default())
        .unwrap();
    let mut rng = Rng::new(1);
    for k in 0..500 {
        let q: Vec<f64> = (0..4).map(|_| rng.range(-1.0, 1.0)).collect();
        let qd: Vec<f64> = (0..4).map(|_| rng.normal()).collect();
        let t = 0.004 * k as f64;
        legacy
            .step(t, &q, &qd, &[0.0; 4], &qd, &[0.1; 4], 0.004)
            .unwrap();
        with.step(t, &q, &qd, &[0.0; 4], &qd, &[0.1; 4], 0.004)
            .unwrap();
        assert_eq!(legacy.p_hat(), with.p_hat(), "step {k}");
    }
}

#[test]
fn invalid_options_are_rejected_with_what_is_allowed() {
    let model = arm();
    let blocks = vec![paper_block(&model), damping_block()];
    let np = 11;
    let try_new = |config: AdaptationConfig, gamma_inv: DMatrix<f64>| {
        let mut p = vec![0.0; np];
        p[0] = 1.0;
        Adaptation::new(&model, &blocks, &gamma_inv, &[true; 11], &mut p, 4, config)
            .map(|_| ())
            .unwrap_err()
            .to_string()
    };
    let id = DMatrix::identity(np, np);
    let e = try_new(
        AdaptationConfig {
            leakage: Leakage::Sigma { sigma: 0.0 },
            ..AdaptationConfig::default()
        },
        id.clone(),
    );
    assert!(e.contains("sigma = 0") && e.contains("> 0 (1/s)"), "{e}");
    let e = try_new(
        AdaptationConfig {
            dead_zone: Some(-1.0),
            ..AdaptationConfig::default()
        },
        id.clone(),
    );
    assert!(e.contains("dead-zone width -1"), "{e}");
    let e = try_new(
        AdaptationConfig {
            laws: vec![BlockLaw::Gradient],
            ..AdaptationConfig::default()
        },
        id.clone(),
    );
    assert!(e.contains("1 laws given for 2 parameter blocks"), "{e}");
    let e = try_new(
        AdaptationConfig {
            laws: vec![BlockLaw::Natural { gain: 1.0 }, BlockLaw::Gradient],
            ..AdaptationConfig::default()
        },
        id.clone(),
    );
    assert!(e.contains("is not a rigid body"), "{e}");
    let mut coupled = id.clone();
    coupled[(0, 8)] = 0.1;
    coupled[(8, 0)] = 0.1;
    let e = try_new(AdaptationConfig::projected(&blocks), coupled);
    assert!(e.contains("block-diagonal"), "{e}");
    let e = try_new(
        AdaptationConfig {
            leakage: Leakage::Sigma { sigma: 0.1 },
            prior: Some(vec![0.0; 3]),
            ..AdaptationConfig::default()
        },
        id,
    );
    assert!(
        e.contains("3 prior values") && e.contains("11 parameters"),
        "{e}"
    );
}
