//! Numerical identifiability of the two paper bodies (paper Eq. 22): SVD of the parameter
//! Jacobians `J_p(t_k)^T` stacked over a run's snapshots. The near-zero singular values give
//! the unidentifiable directions; a combination `a^T p` is identifiable iff `a` is orthogonal
//! to all of them. Also the rank of dM/dφ (the six moments) over poses of the run, and the
//! change of M along the paper's null direction.

use crate::report::{sig4, sig4_list, Claim, ClaimKind, Table};
use iorac_control::{CoriolisMode, PlantModel, TreePlant};
use iorac_dynamics::Factorisation;
use iorac_sim::analysis::RunView;
use iorac_sim::runner::RunOutput;
use iorac_sim::scenario::RunDescription;
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use crate::common::{AnalysisError, Context, PaperBodyInfo, Result};

const ANALYSIS: &str = "identifiability";
/// A projection below this counts as zero (identifiable / inside the null space).
pub const NUMERICAL_ZERO: f64 = 1e-6;
/// φ2,zz alone is called unidentifiable if its null-space component exceeds this.
pub const NOT_IDENTIFIABLE: f64 = 0.1;
/// The rank of dM/dφ the paper's Eq. 22 implies (six moments, one combination missing).
pub const INERTIA_RANK: usize = 5;

/// One combination `a^T p` and its null-space component.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Combination {
    /// Label.
    pub combination: String,
    /// |projection of a/|a| on the null space|.
    pub null_component: f64,
    /// Whether it is identifiable.
    pub identifiable: bool,
}

/// The identifiability figures.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Merit {
    /// Number of snapshots.
    pub snapshots: usize,
    /// Singular values, descending.
    pub singular_values: Vec<f64>,
    /// Threshold (absolute).
    pub threshold: f64,
    /// Relative threshold.
    pub relative_threshold: f64,
    /// Indices of the null singular values.
    pub null: Vec<usize>,
    /// The largest entries of each non-null right singular vector.
    pub vector_text: Vec<String>,
    /// Basis of the null space.
    pub null_directions: Vec<Vec<f64>>,
    /// Distance of the paper's direction from the null space.
    pub expected_direction_distance: f64,
    /// The paper's direction, described.
    pub expected_direction: Option<String>,
    /// Null directions beyond the paper's, described.
    pub further_directions: Vec<String>,
    /// Combinations.
    pub combinations: Vec<Combination>,
    /// Null components of the three c_φ.
    pub c_phi_components: Vec<f64>,
    /// Null components of φ1,xx and φ2,xx.
    pub xx_components: Vec<f64>,
    /// Null component of φ2,zz.
    pub phi2zz_component: f64,
    /// Singular values of dM/dφ over 15 poses.
    pub inertia_singular_values: Vec<f64>,
    /// max |M(p + s n) - M(p)| along the paper's direction.
    pub inertia_change_along_null: f64,
}

fn svd(a: DMatrix<f64>) -> Result<(Vec<f64>, DMatrix<f64>)> {
    let s = a.svd(false, true);
    let vt = s.v_t.ok_or_else(|| AnalysisError::Scenario {
        analysis: ANALYSIS,
        message: "SVD without V".into(),
    })?;
    Ok((s.singular_values.iter().copied().collect(), vt.transpose()))
}

/// Singular values of dM/dφ (the 6 moments) over 15 poses of the run, and the largest change
/// of M along `null` (unit vector in p), with the controller's model.
fn inertia_check(
    d: &RunDescription,
    v: &RunView,
    null: Option<&DVector<f64>>,
) -> Result<(Vec<f64>, f64)> {
    let c = &d.controller;
    let ctl = |e: iorac_control::ControlError| AnalysisError::Scenario {
        analysis: ANALYSIS,
        message: format!("inertia check: {e}"),
    };
    let mut plant = TreePlant::new(
        c.model.clone(),
        c.blocks.clone(),
        CoriolisMode::Exact(Factorisation::Christoffel),
        d.plant.motor_jacobian.clone(),
    )
    .map_err(ctl)?;
    let np = plant.np();
    let nq = c.model.nq();
    let moments: Vec<usize> = c
        .parameter_names
        .iter()
        .enumerate()
        .filter(|(_, n)| n.ends_with(".phi_xx") || n.ends_with(".phi_yy") || n.ends_with(".phi_zz"))
        .map(|(i, _)| i)
        .collect();
    let poses = 15;
    let len = v.t().within(ANALYSIS)?.len();
    let q_cols: Vec<std::borrow::Cow<[f64]>> = c
        .model
        .coordinate_names()
        .iter()
        .map(|j| v.column(&format!("q.{j}")))
        .collect::<std::result::Result<_, _>>()
        .within(ANALYSIS)?;
    let mut rows = DMatrix::zeros(poses * nq * nq, moments.len());
    let mut m0 = DMatrix::zeros(nq, nq);
    let mut m1 = DMatrix::zeros(nq, nq);
    let mut max_change = 0.0f64;
    let p_ref: Vec<f64> = c
        .p_true
        .iter()
        .map(|x| if x.is_finite() { *x } else { 0.0 })
        .collect();
    for k in 0..poses {
        let s = (k + 1) * (len - 1) / (poses + 1);
        let q: Vec<f64> = q_cols.iter().map(|col| col[s]).collect();
        plant.inertia_matrix_at(&q, &p_ref, &mut m0).map_err(ctl)?;
        for (col, &i) in moments.iter().enumerate() {
            let mut p = p_ref.clone();
            p[i] += 1.0;
            plant.inertia_matrix_at(&q, &p, &mut m1).map_err(ctl)?;
            let diff = &m1 - &m0;
            for (e, x) in diff.iter().enumerate() {
                rows[(k * nq * nq + e, col)] = *x;
            }
        }
        if let Some(n) = null {
            let mut p = p_ref.clone();
            for i in 0..np {
                p[i] += n[i] * 2.0; // unit n times 2: s = 1 per moment entry
            }
            plant.inertia_matrix_at(&q, &p, &mut m1).map_err(ctl)?;
            max_change = max_change.max((&m1 - &m0).amax());
        }
    }
    let (sv, _) = svd(rows)?;
    Ok((sv, max_change))
}

/// The identifiability figures of `run` for the two paper bodies `blocks[0]`, `blocks[1]`.
pub fn measure(
    d: &RunDescription,
    run: &RunOutput,
    blocks: &[PaperBodyInfo],
    relative_threshold: f64,
) -> Result<Merit> {
    let names = &d.controller.parameter_names;
    let np = names.len();
    let snaps = &run.regressors;
    if snaps.len() < 2 {
        return Err(AnalysisError::Scenario {
            analysis: ANALYSIS,
            message: "the run kept fewer than two J_p snapshots; set output.regressor_every_s > 0"
                .into(),
        });
    }
    let (sv, vmat) = svd(snaps.stacked_transposes())?;
    let smax = sv.first().copied().unwrap_or(0.0);
    let thresh = relative_threshold * smax;
    let null: Vec<usize> = (0..sv.len()).filter(|&i| sv[i] <= thresh).collect();
    let idx = |n: &str| names.iter().position(|x| x == n);
    let (b1, b2) = (&blocks[0].name, &blocks[1].name);
    let unit = |pairs: &[(String, f64)]| -> Option<DVector<f64>> {
        let mut a = DVector::zeros(np);
        for (n, c) in pairs {
            a[idx(n)?] = *c;
        }
        Some(a)
    };
    let p = |b: &str, n: &str| format!("{b}.{n}");
    let mut combos: Vec<(String, DVector<f64>)> = Vec::new();
    for (label, pairs) in [
        (
            "c_φ,1 = φ2,yy - φ2,zz",
            vec![(p(b2, "phi_yy"), 1.0), (p(b2, "phi_zz"), -1.0)],
        ),
        (
            "c_φ,2 = φ1,yy + φ2,zz",
            vec![(p(b1, "phi_yy"), 1.0), (p(b2, "phi_zz"), 1.0)],
        ),
        (
            "c_φ,3 = φ1,zz + φ2,zz",
            vec![(p(b1, "phi_zz"), 1.0), (p(b2, "phi_zz"), 1.0)],
        ),
    ] {
        if let Some(a) = unit(&pairs) {
            combos.push((label.to_string(), a));
        }
    }
    for (i, n) in names.iter().enumerate() {
        let mut a = DVector::zeros(np);
        a[i] = 1.0;
        combos.push((n.clone(), a));
    }
    let null_vectors: Vec<DVector<f64>> =
        null.iter().map(|&i| vmat.column(i).into_owned()).collect();
    let leak = |a: &DVector<f64>| -> f64 {
        let an = a.normalize();
        null_vectors
            .iter()
            .map(|n| n.dot(&an).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let combinations: Vec<Combination> = combos
        .iter()
        .map(|(label, a)| {
            let l = leak(a);
            Combination {
                combination: label.clone(),
                null_component: l,
                identifiable: l < NUMERICAL_ZERO,
            }
        })
        .collect();
    let expected = unit(&[
        (p(b1, "phi_yy"), -1.0),
        (p(b1, "phi_zz"), -1.0),
        (p(b2, "phi_yy"), 1.0),
        (p(b2, "phi_zz"), 1.0),
    ])
    .map(|x| x.normalize());
    let project = |a: &DVector<f64>| -> DVector<f64> {
        let mut out = DVector::zeros(np);
        for n in &null_vectors {
            out += n * n.dot(a);
        }
        out
    };
    let residual = expected
        .as_ref()
        .map_or(f64::NAN, |e| (e - project(e)).norm());
    let mut extra: Vec<DVector<f64>> = Vec::new();
    for n in &null_vectors {
        let mut r = n.clone();
        if let Some(e) = &expected {
            r -= e * e.dot(&r);
        }
        for x in &extra {
            r -= x * x.dot(&r);
        }
        if r.norm() > NUMERICAL_ZERO {
            extra.push(r.normalize());
        }
    }
    let describe = |a: &DVector<f64>| -> String {
        let k = a.iter().position(|x| x.abs() > 1e-6).unwrap_or(0);
        let s = if a[k] < 0.0 { -1.0 } else { 1.0 };
        a.iter()
            .enumerate()
            .filter(|(_, x)| x.abs() > 1e-6)
            .map(|(i, x)| format!("{} {}", sig4(s * x), names[i]))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let single = |n: &str| {
        idx(n).map_or(f64::NAN, |i| {
            let mut a = DVector::zeros(np);
            a[i] = 1.0;
            leak(&a)
        })
    };
    let vector_text = (0..sv.len())
        .map(|i| {
            if null.contains(&i) {
                "(null space, basis below)".to_string()
            } else {
                let col = vmat.column(i);
                let mut entries: Vec<(usize, f64)> = col.iter().copied().enumerate().collect();
                entries.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
                entries
                    .iter()
                    .take(4)
                    .filter(|(_, x)| x.abs() > 0.05)
                    .map(|(k, x)| format!("{} {}", sig4(*x), names[*k]))
                    .collect::<Vec<_>>()
                    .join(", ")
            }
        })
        .collect();
    let v = RunView::new(d, run);
    let (inertia_sv, m_change) = inertia_check(d, &v, expected.as_ref())?;
    Ok(Merit {
        snapshots: snaps.len(),
        singular_values: sv,
        threshold: thresh,
        relative_threshold,
        null,
        vector_text,
        null_directions: null_vectors
            .iter()
            .map(|n| n.iter().copied().collect())
            .collect(),
        expected_direction_distance: residual,
        expected_direction: expected.as_ref().map(describe),
        further_directions: extra.iter().map(describe).collect(),
        c_phi_components: combinations
            .iter()
            .take(3)
            .map(|c| c.null_component)
            .collect(),
        xx_components: vec![single(&p(b1, "phi_xx")), single(&p(b2, "phi_xx"))],
        phi2zz_component: single(&p(b2, "phi_zz")),
        combinations,
        inertia_singular_values: inertia_sv,
        inertia_change_along_null: m_change,
    })
}

fn inertia_rank(m: &Merit) -> usize {
    let first = m.inertia_singular_values.first().copied().unwrap_or(0.0);
    m.inertia_singular_values
        .iter()
        .filter(|s| **s > 1e-9 * first)
        .count()
}

/// The paper's identifiability claim (Eq. 22), judged on `m`.
pub fn claim(m: &Merit) -> Claim {
    let sv = &m.singular_values;
    let smax = sv.first().copied().unwrap_or(0.0);
    let rank = inertia_rank(m);
    Claim {
        id: "fig3.identifiability".into(),
        kind: ClaimKind::Paper,
        statement: "Identifiability (numerical, Eq. 22): the direction (-1, -1, +1, +1) on (φ1,yy, φ1,zz, φ2,yy, φ2,zz) is unidentifiable (lies in the null space of the stacked regressor), the three c_φ combinations and φ1,xx, φ2,xx are orthogonal to the null space (identifiable), φ2,zz alone is not; M depends on the six moments through rank 5".into(),
        measured: format!(
            "{} singular value(s) ≤ {} σ_max (σ/σ_max: {}); distance of the Eq. 22 direction from the null space {}; null-space components: c_φ {}, φ1,xx/φ2,xx {}, φ2,zz {}; rank of dM/dφ {} (σ = {}); further unidentifiable direction(s) beyond the paper: {}",
            m.null.len(),
            sig4(m.relative_threshold),
            sig4_list(&m.null.iter().map(|&i| sv[i] / smax).collect::<Vec<_>>()),
            sig4(m.expected_direction_distance),
            sig4_list(&m.c_phi_components),
            sig4_list(&m.xx_components),
            sig4(m.phi2zz_component),
            rank,
            sig4_list(&m.inertia_singular_values),
            if m.further_directions.is_empty() {
                "none".to_string()
            } else {
                m.further_directions
                    .iter()
                    .map(|x| format!("({x})"))
                    .collect::<Vec<_>>()
                    .join("; ")
            }
        ),
        holds: m.expected_direction_distance < NUMERICAL_ZERO
            && m.c_phi_components
                .iter()
                .chain(&m.xx_components)
                .all(|l| *l < NUMERICAL_ZERO)
            && m.phi2zz_component > NOT_IDENTIFIABLE
            && rank == INERTIA_RANK,
        note: None,
    }
}

/// The identifiability tables (`period_s`: the snapshot period).
pub fn tables(m: &Merit, period_s: f64) -> Vec<Table> {
    let sv = &m.singular_values;
    let smax = sv.first().copied().unwrap_or(0.0);
    let singular = Table {
        title: format!(
            "Fig. 3 singular values of J_p^T stacked over {} snapshots (every {} s)",
            m.snapshots,
            sig4(period_s)
        ),
        header: [
            "#",
            "σ",
            "σ/σ_max",
            "right singular vector (largest entries)",
        ]
        .map(String::from)
        .to_vec(),
        rows: sv
            .iter()
            .enumerate()
            .map(|(i, s)| {
                vec![
                    (i + 1).to_string(),
                    sig4(*s),
                    sig4(s / smax),
                    m.vector_text[i].clone(),
                ]
            })
            .collect(),
    };
    let mut null_rows = Vec::new();
    if let Some(e) = &m.expected_direction {
        null_rows.push(vec![
            "paper Eq. 22 (inertia): (-1, -1, +1, +1)/2 on (φ1,yy, φ1,zz, φ2,yy, φ2,zz)"
                .to_string(),
            e.clone(),
            format!(
                "distance from the null space {}",
                sig4(m.expected_direction_distance)
            ),
        ]);
    }
    for (k, x) in m.further_directions.iter().enumerate() {
        null_rows.push(vec![
            format!("further direction {}", k + 1),
            x.clone(),
            "in the null space (orthogonal to the first)".into(),
        ]);
    }
    let null = Table {
        title: format!(
            "Fig. 3 unidentifiable directions: basis of the {}-dimensional null space of the stacked regressor",
            m.null.len()
        ),
        header: ["direction", "unit vector in p", "check"].map(String::from).to_vec(),
        rows: null_rows,
    };
    let combination = Table {
        title: format!(
            "Fig. 3 identifiability of combinations a^T p: |projection of a/|a| on the null space| ({} near-zero singular value(s), threshold {} σ_max)",
            m.null.len(),
            sig4(m.relative_threshold)
        ),
        header: ["combination", "null-space component", "identifiable"]
            .map(String::from)
            .to_vec(),
        rows: m
            .combinations
            .iter()
            .map(|c| {
                vec![
                    c.combination.clone(),
                    sig4(c.null_component),
                    if c.identifiable { "yes" } else { "no" }.into(),
                ]
            })
            .collect(),
    };
    let inertia = Table {
        title: "Fig. 3 inertia matrix only through c_φ: singular values of dM/dφ (6 moments) stacked over 15 poses of the run, and max |M(p + s n) - M(p)| along n ∝ (-1, -1, +1, +1) on (φ1,yy, φ1,zz, φ2,yy, φ2,zz), s = 1 kg m² per entry".into(),
        header: ["quantity", "value"].map(String::from).to_vec(),
        rows: vec![
            vec![
                "singular values of dM/dφ".into(),
                sig4_list(&m.inertia_singular_values),
            ],
            vec![
                "max |ΔM| along n (15 poses)".into(),
                sig4(m.inertia_change_along_null),
            ],
        ],
    };
    vec![singular, null, combination, inertia]
}
