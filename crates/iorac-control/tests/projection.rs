//! The Gamma-metric projection onto each block's physical set: the result lies in the set,
//! is the nearest point (KKT conditions and brute-force enumeration of active sets for
//! polyhedra; eigenvalue clipping in the Frobenius metric and the variational inequality
//! for LMI sets), is idempotent, and never raises `½ |p_hat - p|^2_Gamma` for a `p` in the set.

mod common;

use common::*;
use iorac_control::parameter_set::ParameterSet;
use iorac_control::polyhedral::PolyhedralProjector;
use iorac_control::projection::ParameterProjection;
use iorac_control::pseudo_inertia::{
    parameters_of_pseudo_inertia, pseudo_inertia, pseudo_inertia_basis,
};
use iorac_control::spectrahedral::SpectrahedralProjector;
use iorac_control::{AxisBox, Ellipsoid, MassRegion, PhysicalSet};
use nalgebra::{DMatrix, DVector, Matrix4, SMatrix, Vector4};

fn metric_norm2(w: &DMatrix<f64>, a: &[f64], b: &[f64]) -> f64 {
    let d = DVector::from_iterator(a.len(), a.iter().zip(b).map(|(x, y)| x - y));
    d.dot(&(w * &d))
}

/// Brute force: every subset of at most n constraints treated as equalities; the feasible
/// KKT point with non-negative multipliers and the smallest objective.
fn brute_force(rows: &DMatrix<f64>, b: &DVector<f64>, p: &DMatrix<f64>, y: &[f64]) -> Vec<f64> {
    let (m, n) = rows.shape();
    let w = p.clone().try_inverse().unwrap();
    let yv = DVector::from_column_slice(y);
    let mut best: Option<(f64, DVector<f64>)> = None;
    for mask in 0u32..(1 << m) {
        let s: Vec<usize> = (0..m).filter(|i| mask & (1 << i) != 0).collect();
        if s.len() > n {
            continue;
        }
        let a_s = DMatrix::from_fn(s.len(), n, |r, c| rows[(s[r], c)]);
        let x = if s.is_empty() {
            yv.clone()
        } else {
            let gram = &a_s * p * a_s.transpose();
            let Some(inv) = gram.clone().try_inverse() else {
                continue;
            };
            if gram.rank(1e-10) < s.len() {
                continue;
            }
            let rhs = &a_s * &yv - DVector::from_iterator(s.len(), s.iter().map(|&i| b[i]));
            let lambda = inv * rhs;
            if lambda.iter().any(|l| *l < -1e-12) {
                continue;
            }
            &yv - p * a_s.transpose() * lambda
        };
        let feasible = (0..m).all(|i| {
            let v: f64 = (0..n).map(|k| rows[(i, k)] * x[k]).sum();
            v <= b[i] + 1e-10 * (1.0 + b[i].abs())
        });
        if feasible {
            let f = (&x - &yv).dot(&(&w * (&x - &yv)));
            if best.as_ref().is_none_or(|(bf, _)| f < *bf) {
                best = Some((f, x));
            }
        }
    }
    best.expect("the set is not empty").1.as_slice().to_vec()
}

#[test]
fn paper_body_projection_is_the_kkt_point_and_matches_brute_force() {
    let model = arm();
    let set = ParameterSet::new(&model, &[paper_block(&model)], &[paper_set()]).unwrap();
    let block = &set.blocks()[0];
    assert_eq!(block.rows().nrows(), 10);
    let mut rng = Rng::new(7);
    let mut active_counts = [0usize; 8];
    for case in 0..300 {
        // a full metric for half the cases, a diagonal one for the others
        let p = if case % 2 == 0 {
            rng.spd(7, 0.05, 5.0)
        } else {
            DMatrix::from_diagonal(&DVector::from_fn(7, |_, _| rng.range(0.05, 5.0)))
        };
        let mut solver = PolyhedralProjector::new(block.rows().clone(), p.clone());
        let y: Vec<f64> = (0..7).map(|_| 2.0 * rng.normal()).collect();
        let mut x = y.clone();
        solver.project(&mut x, block.bounds().as_slice()).unwrap();
        assert!(
            block.contains(&x),
            "case {case}: {:?}",
            block.violations(&x)
        );
        // KKT: x = y - P A^T lambda, lambda >= 0, lambda_i > 0 only on active constraints
        let lambda = solver.multipliers();
        assert!(lambda.iter().all(|l| *l >= 0.0));
        let correction = &p * block.rows().transpose() * lambda;
        let scale = 1.0 + y.iter().map(|v| v.abs()).fold(0.0, f64::max);
        for k in 0..7 {
            assert!(
                (x[k] - y[k] + correction[k]).abs() <= 1e-12 * scale,
                "case {case}: stationarity residual {}",
                x[k] - y[k] + correction[k]
            );
        }
        let mut active = 0;
        for i in 0..block.rows().nrows() {
            if lambda[i] > 0.0 {
                active += 1;
                let v: f64 = (0..7).map(|k| block.rows()[(i, k)] * x[k]).sum();
                assert!(
                    (v - block.bounds()[i]).abs() <= 1e-12 * scale,
                    "case {case}: constraint {i} has a multiplier but is inactive"
                );
            }
        }
        active_counts[active.min(7)] += 1;
        // brute force agrees: both solve the same KKT system, differences are round-off
        // amplified by the conditioning of A P A^T (eigenvalues of P within [0.05, 5])
        let reference = brute_force(block.rows(), block.bounds(), &p, &y);
        for k in 0..7 {
            assert!(
                (x[k] - reference[k]).abs() <= 1e-9 * scale,
                "case {case}: entry {k}: {} vs brute force {}",
                x[k],
                reference[k]
            );
        }
        // idempotent, bit for bit
        let mut again = x.clone();
        let outcome = solver
            .project(&mut again, block.bounds().as_slice())
            .unwrap();
        assert!(!outcome.moved);
        assert_eq!(again, x);
    }
    println!("active-set sizes over the cases: {active_counts:?}");
    assert!(
        active_counts[2..].iter().sum::<usize>() > 50,
        "the cases should exercise several active constraints"
    );
}

#[test]
fn projection_never_raises_the_lyapunov_parameter_term_for_a_point_of_the_set() {
    let model = arm();
    let blocks = [paper_block(&model), damping_block(), bmflc_block()];
    let bmflc_len = blocks[2].len();
    let sets = [
        paper_set(),
        PhysicalSet::Damping {
            maximum: Some(vec![0.5; 4]),
        },
        PhysicalSet::Box {
            lower: vec![-0.3; bmflc_len],
            upper: vec![0.3; bmflc_len],
        },
    ];
    let np: usize = blocks.iter().map(|b| b.len()).sum();
    let mut rng = Rng::new(11);
    for case in 0..200 {
        // block-diagonal Gamma^-1, full inside the paper body and the damping block (the
        // damping box then goes through the active-set solver), diagonal for the BMFLC
        let mut gamma_inv = DMatrix::zeros(np, np);
        gamma_inv
            .view_mut((0, 0), (7, 7))
            .copy_from(&rng.spd(7, 0.01, 10.0));
        gamma_inv
            .view_mut((7, 7), (4, 4))
            .copy_from(&rng.spd(4, 0.01, 10.0));
        for i in 11..np {
            gamma_inv[(i, i)] = rng.range(0.01, 10.0);
        }
        let gamma = gamma_inv.clone().try_inverse().unwrap();
        let set = ParameterSet::new(&model, &blocks, &sets).unwrap();
        let mut projection = ParameterProjection::new(set, &gamma_inv, &vec![true; np]).unwrap();
        let mut truth: Vec<f64> = random_paper_body(&mut rng).to_vec();
        for _ in 0..4 {
            truth.push(rng.range(0.0, 0.5));
        }
        for _ in 0..bmflc_len {
            truth.push(rng.range(-0.3, 0.3));
        }
        assert!(projection.set().contains(&truth));
        let y: Vec<f64> = truth.iter().map(|v| v + 1.5 * rng.normal()).collect();
        let mut x = y.clone();
        projection.project(&truth, &mut x);
        assert!(projection.set().contains(&x), "case {case}");
        let before = 0.5 * metric_norm2(&gamma, &y, &truth);
        let after = 0.5 * metric_norm2(&gamma, &x, &truth);
        assert!(
            after <= before,
            "case {case}: the parameter term rose from {before} to {after}"
        );
        assert!(projection.statistics().iter().all(|s| s.failures == 0));
    }
}

#[test]
fn box_sets_clamp_with_a_diagonal_metric_exactly_as_the_active_set_solver() {
    let model = arm();
    let blocks = [damping_block()];
    let sets = [PhysicalSet::Damping {
        maximum: Some(vec![0.2, 0.3, 0.4, 0.5]),
    }];
    let mut rng = Rng::new(3);
    for _ in 0..100 {
        let gamma_inv = DMatrix::from_diagonal(&DVector::from_fn(4, |_, _| rng.range(0.1, 3.0)));
        let set = ParameterSet::new(&model, &blocks, &sets).unwrap();
        let block = set.blocks()[0].clone();
        let mut clamp = ParameterProjection::new(set, &gamma_inv, &[true; 4]).unwrap();
        let y: Vec<f64> = (0..4).map(|_| rng.normal()).collect();
        let mut x = y.clone();
        clamp.project(&[0.1; 4], &mut x);
        let mut solver = PolyhedralProjector::new(block.rows().clone(), gamma_inv.clone());
        let mut z = y.clone();
        solver.project(&mut z, block.bounds().as_slice()).unwrap();
        // the active-set solver aims at the box shrunk by its round-off margin
        // 64 eps (|b| + |y|_inf) (module doc of `polyhedral`) and adds the round-off of
        // y - (y - b) (2 eps (|y| + |b|)); the clamp is exact
        let size = y.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        for k in 0..4 {
            let b = [0.2, 0.3, 0.4, 0.5][k];
            let allowance = 66.0 * f64::EPSILON * (b + size);
            assert!((x[k] - z[k]).abs() <= allowance, "{x:?} vs {z:?}");
            assert!(x[k] >= 0.0 && x[k] <= b);
            assert!(z[k] >= 0.0 && z[k] <= b);
        }
    }
}

#[test]
fn parameters_that_are_not_adapted_stay_fixed_and_the_rest_is_projected() {
    let model = arm();
    let set = ParameterSet::new(&model, &[paper_block(&model)], &[paper_set()]).unwrap();
    let mut rng = Rng::new(5);
    let truth = random_paper_body(&mut rng);
    let gamma_inv = DMatrix::identity(7, 7);
    // the mass is known; moments and weights adapt
    let adapt = [false, true, true, true, true, true, true];
    let mut projection = ParameterProjection::new(set, &gamma_inv, &adapt).unwrap();
    for _ in 0..100 {
        let mut y = truth;
        for v in y.iter_mut().skip(1) {
            *v += rng.normal();
        }
        let mut x = y;
        projection.project(&truth, &mut x);
        assert_eq!(x[0], truth[0]);
        assert!(projection.set().contains(&x));
    }
}

/// The ten-parameter metric of the Frobenius norm of `J`: `W_kl = <J(e_k), J(e_l)>`.
fn frobenius_metric() -> SMatrix<f64, 10, 10> {
    SMatrix::<f64, 10, 10>::from_fn(|k, l| {
        pseudo_inertia_basis(k)
            .component_mul(&pseudo_inertia_basis(l))
            .sum()
    })
}

fn body_solver(set: &ParameterSet, metric: SMatrix<f64, 10, 10>) -> SpectrahedralProjector {
    let b = &set.blocks()[0];
    let lmi = b.lmi().unwrap();
    let mut basis = [Matrix4::zeros(); 10];
    basis.copy_from_slice(&lmi.basis);
    let rows = (0..b.rows().nrows())
        .map(|i| std::array::from_fn(|k| b.rows()[(i, k)]))
        .collect();
    let mut interior = [0.0; 10];
    interior.copy_from_slice(b.interior_point().unwrap());
    let size = if lmi.constant[(3, 3)] == 1.0 { 3 } else { 4 };
    SpectrahedralProjector::new(
        lmi.constant,
        basis,
        size,
        rows,
        b.bounds().as_slice().to_vec(),
        metric,
        metric.try_inverse().unwrap(),
        interior,
    )
}

#[test]
fn rigid_body_projection_in_the_frobenius_metric_is_eigenvalue_clipping() {
    let model = arm();
    let set = ParameterSet::new(
        &model,
        &[rigid_block(&model)],
        &[PhysicalSet::physical(&rigid_block(&model))],
    )
    .unwrap();
    let w = frobenius_metric();
    let mut solver = body_solver(&set, w);
    let mut rng = Rng::new(21);
    let mut worst = 0.0f64;
    let mut newton = 0;
    let mut largest_distance = 0.0f64;
    let mut cases = 0;
    for case in 0..100 {
        let j = Matrix4::from_fn(|_, _| rng.normal());
        let j = (j + j.transpose()) * 0.5;
        let y: [f64; 10] = parameters_of_pseudo_inertia(&j);
        let e = j.symmetric_eigen();
        if e.eigenvalues.min() >= 0.0 {
            continue;
        }
        let clipped = e.eigenvectors
            * Matrix4::from_diagonal(&e.eigenvalues.map(|v: f64| v.max(0.0)))
            * e.eigenvectors.transpose();
        let exact = parameters_of_pseudo_inertia(&clipped);
        let mut x = y;
        let outcome = solver.project(&mut x, b_start(&set)).unwrap();
        assert!(outcome.moved);
        cases += 1;
        assert!(pseudo_inertia(&x).cholesky().is_some(), "case {case}");
        // strong convexity: ½ |x - x*|_W^2 <= certified gap
        let d = SMatrix::<f64, 10, 1>::from_fn(|k, _| x[k] - exact[k]);
        let distance2 = d.dot(&(w * d));
        worst = worst.max(distance2 / outcome.gap.max(f64::MIN_POSITIVE));
        assert!(
            0.5 * distance2 <= outcome.gap,
            "case {case}: ½|x - x*|^2 = {} above the certified gap {}",
            0.5 * distance2,
            outcome.gap
        );
        let scale = {
            let dy = SMatrix::<f64, 10, 1>::from_fn(|k, _| y[k] - exact[k]);
            dy.dot(&(w * dy))
        };
        assert!(
            outcome.converged(),
            "case {case}: gap {} above the tolerance {}",
            outcome.gap,
            outcome.tolerance
        );
        newton += outcome.newton_steps;
        largest_distance = largest_distance.max(distance2 / scale);
    }
    println!(
        "{cases} cases: largest |x - x*|^2 / gap {worst:.3e}, largest |x - x*|^2 / |y - x*|^2 {largest_distance:.3e}, Newton steps per projection {:.1}",
        newton as f64 / cases as f64
    );
}

fn b_start(set: &ParameterSet) -> &[f64] {
    set.blocks()[0].interior_point().unwrap()
}

/// Random rigid bodies of point masses inside the ellipsoid and the centre-of-mass box.
fn random_rigid_body(rng: &mut Rng, e: &Ellipsoid, com: &AxisBox) -> [f64; 10] {
    let mut j = Matrix4::zeros();
    let mut placed = 0;
    while placed < 6 {
        let x = [0, 1, 2].map(|k| rng.range(-1.0, 1.0) * e.semi_axes[k] + e.centre[k]);
        let inside_e: f64 = (0..3)
            .map(|k| ((x[k] - e.centre[k]) / e.semi_axes[k]).powi(2))
            .sum();
        let inside_box = (0..3).all(|k| x[k] >= com.lower[k] && x[k] <= com.upper[k]);
        if inside_e <= 1.0 && inside_box {
            let v = Vector4::new(x[0], x[1], x[2], 1.0);
            j += v * v.transpose() * rng.range(0.2, 1.0);
            placed += 1;
        }
    }
    parameters_of_pseudo_inertia(&j)
}

#[test]
fn rigid_body_projection_with_a_mass_region_satisfies_the_variational_inequality() {
    let model = arm();
    let ellipsoid = Ellipsoid {
        centre: [0.0, 0.05, 0.0],
        semi_axes: [0.1, 0.2, 0.15],
    };
    let com = AxisBox {
        lower: [-0.05, 0.0, -0.1],
        upper: [0.05, 0.15, 0.1],
    };
    let spec = PhysicalSet::RigidBody {
        minimum_mass: 0.5,
        centre_of_mass: Some(com),
        mass_region: Some(MassRegion::Ellipsoid(ellipsoid)),
    };
    let set = ParameterSet::new(&model, &[rigid_block(&model)], &[spec]).unwrap();
    let block = &set.blocks()[0];
    let mut rng = Rng::new(33);
    let mut newton = 0;
    for case in 0..60 {
        let p = rng.spd(10, 0.01, 1.0);
        let w = p.clone().try_inverse().unwrap();
        let w10 = SMatrix::<f64, 10, 10>::from_fn(|r, c| w[(r, c)]);
        let mut solver = body_solver(&set, w10);
        let truth = random_rigid_body(&mut rng, &ellipsoid, &com);
        assert!(block.contains(&truth), "{:?}", block.violations(&truth));
        let y: [f64; 10] = std::array::from_fn(|k| truth[k] + 0.5 * rng.normal());
        let mut x = y;
        let outcome = solver.project(&mut x, &truth).unwrap();
        newton += outcome.newton_steps;
        assert!(
            outcome.converged(),
            "case {case}: gap {} > {}",
            outcome.gap,
            outcome.tolerance
        );
        assert!(
            block.contains(&x),
            "case {case}: {:?}",
            block.violations(&x)
        );
        assert!(solver.contains_strictly(&x));
        // idempotent: a strictly feasible point is returned as it is
        let mut again = x;
        assert!(!solver.project(&mut again, &x).unwrap().moved);
        assert_eq!(again, x);
        // variational inequality (y - x)^T W (z - x) <= 0 for z in the set, up to the
        // certified distance to the exact projection: |x - x*|_W <= sqrt(2 gap)
        let radius = (2.0 * outcome.gap).sqrt();
        let norm = |a: &[f64], b: &[f64]| metric_norm2(&w, a, b).sqrt();
        for _ in 0..20 {
            let z = random_rigid_body(&mut rng, &ellipsoid, &com);
            let mut vi = 0.0;
            let mut wz = [0.0; 10];
            for r in 0..10 {
                for c in 0..10 {
                    wz[r] += w[(r, c)] * (z[c] - x[c]);
                }
            }
            for r in 0..10 {
                vi += (y[r] - x[r]) * wz[r];
            }
            let allowance = radius * (norm(&z, &x) + norm(&y, &x) + radius);
            assert!(
                vi <= allowance,
                "case {case}: (y - x)^T W (z - x) = {vi} > {allowance}"
            );
            // and the Lyapunov parameter term does not rise for z
            assert!(metric_norm2(&w, &x, &z) <= metric_norm2(&w, &y, &z));
        }
    }
    println!("Newton steps per projection: {:.1}", newton as f64 / 60.0);
}

#[test]
fn full_inertia_paper_body_projection_is_strictly_feasible_and_lowers_the_distance() {
    let model = arm();
    let spec = PhysicalSet::PaperBodyFullInertia {
        minimum_mass: 0.5,
        centre_of_mass: Some(com_box()),
    };
    let set = ParameterSet::new(&model, &[full_block(&model)], &[spec]).unwrap();
    let block = &set.blocks()[0];
    let mut rng = Rng::new(44);
    for case in 0..60 {
        let p = rng.spd(10, 0.05, 2.0);
        let w = p.clone().try_inverse().unwrap();
        let mut solver = body_solver(&set, SMatrix::<f64, 10, 10>::from_fn(|r, c| w[(r, c)]));
        // a valid body: the paper body's mass and weights, a random PSD second moment
        let paper = random_paper_body(&mut rng);
        let a = nalgebra::Matrix3::from_fn(|_, _| rng.normal() * 0.2);
        let sigma = a * a.transpose();
        let inertia = nalgebra::Matrix3::identity() * sigma.trace() - sigma;
        let truth = [
            paper[0],
            inertia[(0, 0)],
            inertia[(0, 1)],
            inertia[(0, 2)],
            inertia[(1, 1)],
            inertia[(1, 2)],
            inertia[(2, 2)],
            paper[4],
            paper[5],
            paper[6],
        ];
        assert!(block.contains(&truth));
        let y: [f64; 10] = std::array::from_fn(|k| truth[k] + rng.normal());
        let mut x = y;
        solver.project(&mut x, &truth).unwrap();
        assert!(
            block.contains(&x),
            "case {case}: {:?}",
            block.violations(&x)
        );
        assert!(metric_norm2(&w, &x, &truth) <= metric_norm2(&w, &y, &truth));
    }
}

#[test]
fn invalid_sets_are_rejected_with_what_is_allowed() {
    let model = arm();
    let paper = paper_block(&model);
    let err = |block: &iorac_control::ParameterBlock, set: PhysicalSet| {
        ParameterSet::new(&model, std::slice::from_ref(block), &[set])
            .unwrap_err()
            .to_string()
    };
    let e = err(
        &paper,
        PhysicalSet::PaperBody {
            minimum_mass: -1.0,
            centre_of_mass: None,
        },
    );
    assert!(e.contains("minimum_mass = -1") && e.contains(">= 0"), "{e}");
    let e = err(
        &paper,
        PhysicalSet::PaperBody {
            minimum_mass: 0.0,
            centre_of_mass: Some(AxisBox {
                lower: [0.0, 0.3, 0.0],
                upper: [0.1, 0.2, 0.1],
            }),
        },
    );
    assert!(e.contains("axis y") && e.contains("lower < upper"), "{e}");
    let e = err(&paper, PhysicalSet::Damping { maximum: None });
    assert!(
        e.contains("does not fit") && e.contains("paper_body"),
        "{e}"
    );
    let e = err(
        &damping_block(),
        PhysicalSet::Damping {
            maximum: Some(vec![1.0; 3]),
        },
    );
    assert!(
        e.contains("3 maximum dampings") && e.contains("4 coordinates"),
        "{e}"
    );
    let e = err(
        &rigid_block(&model),
        PhysicalSet::RigidBody {
            minimum_mass: 0.0,
            centre_of_mass: Some(AxisBox {
                lower: [1.0, 1.0, 1.0],
                upper: [2.0, 2.0, 2.0],
            }),
            mass_region: Some(MassRegion::Ellipsoid(Ellipsoid {
                centre: [0.0; 3],
                semi_axes: [0.1; 3],
            })),
        },
    );
    assert!(e.contains("no interior point"), "{e}");
    let e = err(
        &bmflc_block(),
        PhysicalSet::Box {
            lower: vec![0.0; 8],
            upper: vec![-1.0; 8],
        },
    );
    assert!(e.contains("lower <= upper"), "{e}");
}

#[test]
fn the_physical_set_flags_an_impossible_paper_body_and_accepts_negative_vertex_weights() {
    let model = arm();
    let set = ParameterSet::physical(&model, &[paper_block(&model)]).unwrap();
    // the triangle inequality fails: phi_zz > phi_xx + phi_yy
    let impossible = [4.5, 0.1, 0.2, 0.5, 1.0, 1.0, 1.0];
    assert!(!set.contains(&impossible));
    let v = set.violations(&impossible);
    assert_eq!(v.len(), 1, "{v:?}");
    assert!(v[0].contains("phi_zz <= phi_xx + phi_yy"), "{v:?}");
    // a negative weight (centre of mass outside the tetrahedron) is physical
    let outside = [4.5, 0.87, 0.18, 1.03, -0.24, 1.66, 0.65];
    assert!(set.contains(&outside), "{:?}", set.violations(&outside));
}

#[test]
fn moving_the_tetrahedron_refreshes_the_centre_of_mass_rows() {
    use iorac_control::{AdaptationConfig, BlockLaw, Controller, Feedback};
    use iorac_dynamics::Pose;
    let model = arm();
    let blocks = vec![paper_block(&model), full_block(&model)];
    let full_set = PhysicalSet::PaperBodyFullInertia {
        minimum_mass: 0.5,
        centre_of_mass: Some(com_box()),
    };
    let plant = common::plant_view(&model, &blocks);
    let gains = common::gains(4, 2.0, DMatrix::identity(17, 17));
    let mut controller = Controller::new(plant, gains, Feedback::IoRac, &[0.0; 17], vec![true; 17])
        .unwrap()
        .with_adaptation(
            &model,
            &blocks,
            AdaptationConfig {
                laws: vec![
                    BlockLaw::Projection(paper_set()),
                    BlockLaw::Projection(full_set.clone()),
                ],
                ..AdaptationConfig::default()
            },
        )
        .unwrap();
    // move vertex 2 by 3 cm
    let v2 = model.frame_index("v2").unwrap();
    let moved = Pose::from_translation(nalgebra::Vector3::new(
        VERTICES[2][0] + 0.03,
        VERTICES[2][1],
        VERTICES[2][2],
    ));
    controller
        .plant_mut()
        .set_frame_placement(v2, moved)
        .unwrap();
    controller.refresh_set_geometry().unwrap();
    let refreshed = controller.adaptation().projection().unwrap().set();
    let fresh = ParameterSet::new(
        controller.plant().model(),
        &blocks,
        &[paper_set(), full_set],
    )
    .unwrap();
    for (a, b) in refreshed.blocks().iter().zip(fresh.blocks()) {
        assert_eq!(a.rows(), b.rows());
        assert_eq!(a.interior_point(), b.interior_point());
    }
    let stale = ParameterSet::new(&model, &blocks[..1], &[paper_set()]).unwrap();
    assert_ne!(stale.blocks()[0].rows(), refreshed.blocks()[0].rows());
    // the next steps project onto the moved set
    for k in 0..50 {
        controller
            .step(
                0.004 * k as f64,
                &[0.3; 4],
                &[1.0; 4],
                &[0.0; 4],
                &[0.0; 4],
                &[2.0; 4],
                0.004,
            )
            .unwrap();
        assert!(fresh.contains(controller.p_hat().as_slice()));
    }
}
