//! The convex sets of physically valid parameters, one per parameter block (paper Eqs. 3,
//! 20-21): linear inequalities `A p <= b` and, for full inertia tensors, the linear matrix
//! inequality `F(p) = F_0 + sum_k p_k F_k >= 0` on the pseudo-inertia (Wensing, Kim & Slotine,
//! RA-L 2018, Theorem 1 and Sec. IV-B for mass regions).
//!
//! * paper body `[m, phi_xx, phi_yy, phi_zz, c1, c2, c3]` (mass at the body frame origin,
//!   diagonal moments there, weight through tetrahedron vertex masses): `m >= m_min`, the
//!   triangle inequalities `phi_i <= phi_j + phi_k` (they imply `phi >= 0`; together they
//!   say the second moments `Sigma = tr(phi)/2 - phi` of the mass distribution are
//!   non-negative), and optionally the centre of mass the weights give,
//!   `(m v_4 + sum_j c_j (v_j - v_4)) / m`, inside a box of the body frame — linear in
//!   `(m, c)`. The vertex weights themselves may be negative (a centre of mass outside the
//!   tetrahedron), so `c >= 0` is not part of the set;
//! * full-inertia paper body: the same with `tr(I)/2 1 - I >= 0` (a 3x3 LMI);
//! * rigid body (ten standard parameters): pseudo-inertia `J(pi) >= 0`, `m >= m_min`, an
//!   optional centre-of-mass box and an optional region holding all the mass: an ellipsoid
//!   (`tr(Q J) >= 0`, exact, ibid. Eq. 11) or a box (the three slab conditions
//!   `E[(x_k - c_k)^2] <= r_k^2`, necessary conditions for a distribution in the box);
//! * joint damping: `d >= 0`, optionally `d <= d_max`;
//! * any block (e.g. the BMFLC weights): a box `lower <= p <= upper`.
//!
//! Membership is decided up to the round-off of evaluating a constraint (a few units in the
//! last place of its terms), so that points the projection puts on the boundary count as
//! inside.

use iorac_dynamics::{forward_kinematics, frame_pose, Data, Model};
use nalgebra::{DMatrix, DVector, Matrix3, Matrix4, Vector3};

use crate::blocks::ParameterBlock;
use crate::error::{ControlError, Result};
use crate::pseudo_inertia::{
    parameters_of_pseudo_inertia, pseudo_inertia_adjoint, pseudo_inertia_basis,
    second_moment_of_rotational_inertia, RIGID_BODY_PARAMETERS,
};

/// Round-off allowance of a constraint evaluation, in units of the sum of its terms'
/// magnitudes.
pub const ROUND_OFF: f64 = 16.0 * f64::EPSILON;

/// An axis-aligned box in the block body's frame (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisBox {
    /// Lower corner (m).
    pub lower: [f64; 3],
    /// Upper corner (m).
    pub upper: [f64; 3],
}

/// An axis-aligned ellipsoid in the block body's frame (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ellipsoid {
    /// Centre (m).
    pub centre: [f64; 3],
    /// Semi-axes along the body axes x, y, z (m), > 0.
    pub semi_axes: [f64; 3],
}

/// A region of the body frame that holds all of a rigid body's mass.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MassRegion {
    /// Mass inside an ellipsoid: `tr(Q J) >= 0` (exact with `J >= 0`; Wensing, Kim &
    /// Slotine 2018, Eq. 11).
    Ellipsoid(Ellipsoid),
    /// Mass inside a box: the three slab conditions (necessary, not sufficient).
    Box(AxisBox),
}

/// The physically valid set of one parameter block (module doc).
#[derive(Clone, Debug, PartialEq)]
pub enum PhysicalSet {
    /// No constraint.
    Unconstrained,
    /// Paper body (Eqs. 20-21): `m >= minimum_mass`, triangle inequalities of the diagonal
    /// moments, optionally the centre of mass in a box.
    PaperBody {
        /// Smallest admissible mass (kg), >= 0.
        minimum_mass: f64,
        /// Optional box for the centre of mass given by the tetrahedron weights.
        centre_of_mass: Option<AxisBox>,
    },
    /// Full-inertia paper body: `m >= minimum_mass`, `tr(I)/2 1 - I >= 0`, optionally the
    /// centre of mass in a box.
    PaperBodyFullInertia {
        /// Smallest admissible mass (kg), >= 0.
        minimum_mass: f64,
        /// Optional box for the centre of mass given by the tetrahedron weights.
        centre_of_mass: Option<AxisBox>,
    },
    /// Rigid body: pseudo-inertia `J >= 0`, `m >= minimum_mass`, optional centre-of-mass box
    /// and mass region.
    RigidBody {
        /// Smallest admissible mass (kg), >= 0.
        minimum_mass: f64,
        /// Optional box for the centre of mass `h / m`.
        centre_of_mass: Option<AxisBox>,
        /// Optional region holding all the mass.
        mass_region: Option<MassRegion>,
    },
    /// Joint damping: `0 <= d_k` and, if given, `d_k <= maximum[k]` (N m s/rad).
    Damping {
        /// Optional upper bounds, one per coordinate of the block.
        maximum: Option<Vec<f64>>,
    },
    /// `lower <= p <= upper` entry by entry (e.g. BMFLC weights).
    Box {
        /// Lower bounds, one per parameter of the block.
        lower: Vec<f64>,
        /// Upper bounds, one per parameter of the block.
        upper: Vec<f64>,
    },
}

impl PhysicalSet {
    /// The plain physical set of a block: zero minimum mass and no boxes for bodies,
    /// `d >= 0` for damping, unconstrained for a BMFLC (its weights have no physical sign).
    pub fn physical(block: &ParameterBlock) -> Self {
        match block {
            ParameterBlock::PaperBody { .. } => Self::PaperBody {
                minimum_mass: 0.0,
                centre_of_mass: None,
            },
            ParameterBlock::PaperBodyFullInertia { .. } => Self::PaperBodyFullInertia {
                minimum_mass: 0.0,
                centre_of_mass: None,
            },
            ParameterBlock::RigidBody { .. } => Self::RigidBody {
                minimum_mass: 0.0,
                centre_of_mass: None,
                mass_region: None,
            },
            ParameterBlock::JointDamping { .. } => Self::Damping { maximum: None },
            ParameterBlock::Bmflc { .. } => Self::Unconstrained,
        }
    }

    /// Short name ("unconstrained", "paper_body", ...).
    pub fn name(&self) -> &'static str {
        match self {
            Self::Unconstrained => "unconstrained",
            Self::PaperBody { .. } => "paper_body",
            Self::PaperBodyFullInertia { .. } => "paper_body_full",
            Self::RigidBody { .. } => "rigid_body",
            Self::Damping { .. } => "damping",
            Self::Box { .. } => "box",
        }
    }
}

/// A linear matrix inequality `F(x) = F_0 + sum_k x_k F_k >= 0` of size at most 4 (smaller
/// ones are padded with a unit diagonal entry in `F_0`).
#[derive(Clone, Debug, PartialEq)]
pub struct Lmi {
    /// `F_0`.
    pub constant: Matrix4<f64>,
    /// `F_k`, one per parameter of the block.
    pub basis: Vec<Matrix4<f64>>,
}

impl Lmi {
    /// `F(x)`.
    pub fn value(&self, x: &[f64]) -> Matrix4<f64> {
        let mut f = self.constant;
        for (fk, xk) in self.basis.iter().zip(x) {
            if *xk != 0.0 {
                f += fk * *xk;
            }
        }
        f
    }

    /// Whether `F(x)` is positive semidefinite up to round-off.
    pub fn contains(&self, x: &[f64]) -> bool {
        let f = self.value(x);
        let slack = ROUND_OFF * (1.0 + self.magnitude(x));
        (f + Matrix4::identity() * slack).cholesky().is_some()
    }

    /// `sum |F_0| + sum_k |x_k| |F_k|` (Frobenius), the scale of the round-off of `F(x)`.
    fn magnitude(&self, x: &[f64]) -> f64 {
        self.constant.norm()
            + self
                .basis
                .iter()
                .zip(x)
                .map(|(f, v)| f.norm() * v.abs())
                .sum::<f64>()
    }
}

/// The constraints of one block's physical set in the block's parameter coordinates.
#[derive(Clone, Debug, PartialEq)]
pub struct BlockConstraints {
    name: String,
    set: PhysicalSet,
    len: usize,
    rows: DMatrix<f64>,
    bounds: DVector<f64>,
    row_names: Vec<String>,
    lmi: Option<Lmi>,
    entry_box: Option<(Vec<f64>, Vec<f64>)>,
    interior: Option<Vec<f64>>,
    /// Tetrahedron of a paper body (for the centre-of-mass rows), body-frame vertices.
    vertices: Option<[usize; 4]>,
    body: Option<usize>,
}

impl BlockConstraints {
    /// Block name.
    pub fn name(&self) -> &str {
        &self.name
    }
    /// The set description.
    pub fn physical_set(&self) -> &PhysicalSet {
        &self.set
    }
    /// Number of parameters of the block.
    pub fn len(&self) -> usize {
        self.len
    }
    /// Whether the block has no parameters.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// Rows `A` of the linear constraints `A p <= b`.
    pub fn rows(&self) -> &DMatrix<f64> {
        &self.rows
    }
    /// Right-hand sides `b`.
    pub fn bounds(&self) -> &DVector<f64> {
        &self.bounds
    }
    /// What each linear constraint says, in the block's terms.
    pub fn row_names(&self) -> &[String] {
        &self.row_names
    }
    /// The LMI of the set, if any.
    pub fn lmi(&self) -> Option<&Lmi> {
        self.lmi.as_ref()
    }
    /// Entry-wise bounds when the set is a box (damping, box sets), else `None`.
    pub fn entry_box(&self) -> Option<(&[f64], &[f64])> {
        self.entry_box
            .as_ref()
            .map(|(l, u)| (l.as_slice(), u.as_slice()))
    }
    /// A strictly feasible point (sets with an LMI).
    pub fn interior_point(&self) -> Option<&[f64]> {
        self.interior.as_deref()
    }
    /// Whether the set has no constraint at all.
    pub fn is_unconstrained(&self) -> bool {
        self.rows.nrows() == 0 && self.lmi.is_none()
    }

    /// Violation of linear constraint `i` at `p` beyond round-off (`<= 0` inside).
    pub fn row_excess(&self, i: usize, p: &[f64]) -> f64 {
        let mut value = -self.bounds[i];
        let mut magnitude = self.bounds[i].abs();
        for (j, pj) in p.iter().enumerate().take(self.len) {
            let term = self.rows[(i, j)] * pj;
            value += term;
            magnitude += term.abs();
        }
        value - ROUND_OFF * magnitude
    }

    /// Whether `p` (the block's parameters) lies in the set, up to round-off.
    pub fn contains(&self, p: &[f64]) -> bool {
        p.len() == self.len
            && p.iter().all(|v| v.is_finite())
            && (0..self.rows.nrows()).all(|i| self.row_excess(i, p) <= 0.0)
            && self.lmi.as_ref().is_none_or(|l| l.contains(p))
    }

    /// The constraints `p` violates, in words (empty if `p` is inside); allocates.
    pub fn violations(&self, p: &[f64]) -> Vec<String> {
        let mut out = Vec::new();
        if p.len() != self.len {
            out.push(format!(
                "{} values given, the block has {}",
                p.len(),
                self.len
            ));
            return out;
        }
        if let Some(i) = p.iter().position(|v| !v.is_finite()) {
            out.push(format!("entry {i} is not finite ({})", p[i]));
            return out;
        }
        for i in 0..self.rows.nrows() {
            let excess = self.row_excess(i, p);
            if excess > 0.0 {
                out.push(format!("{} (violated by {excess:.3e})", self.row_names[i]));
            }
        }
        if let Some(l) = &self.lmi {
            if !l.contains(p) {
                let e = l.value(p).symmetric_eigen().eigenvalues.min();
                out.push(format!(
                    "{} (smallest eigenvalue {e:.3e})",
                    match self.set {
                        PhysicalSet::RigidBody { .. } => "pseudo-inertia positive semidefinite",
                        _ => "second moments tr(I)/2 1 - I positive semidefinite",
                    }
                ));
            }
        }
        out
    }

    /// Recomputes the centre-of-mass rows of a paper body after its tetrahedron moved in the
    /// model (e.g. identified geometry); no allocation.
    fn refresh_geometry(&mut self, model: &Model, data: &mut Data, zeros: &[f64]) -> Result<()> {
        let (Some(vertices), Some(body)) = (self.vertices, self.body) else {
            return Ok(());
        };
        let box_ = match &self.set {
            PhysicalSet::PaperBody {
                centre_of_mass: Some(b),
                ..
            }
            | PhysicalSet::PaperBodyFullInertia {
                centre_of_mass: Some(b),
                ..
            } => *b,
            _ => return Ok(()),
        };
        let v = vertex_positions(model, data, zeros, body, &vertices)?;
        let first = if matches!(self.set, PhysicalSet::PaperBody { .. }) {
            4
        } else {
            7
        };
        write_tetrahedron_box_rows(&mut self.rows, 1, first, &v, &box_);
        if let (PhysicalSet::PaperBodyFullInertia { minimum_mass, .. }, Some(mut interior)) =
            (&self.set, self.interior.take())
        {
            let ok = fill_full_inertia_interior(self, *minimum_mass, &mut interior);
            self.interior = Some(interior);
            if !ok {
                return Err(ControlError::Set {
                    block: self.name.clone(),
                    message: "after the geometry update the set has no interior point".into(),
                });
            }
        }
        Ok(())
    }
}

/// The physical sets of all blocks of a plant, in parameter order.
#[derive(Clone, Debug)]
pub struct ParameterSet {
    blocks: Vec<BlockConstraints>,
    offsets: Vec<usize>,
    len: usize,
    data: Data,
    zeros: Vec<f64>,
}

impl ParameterSet {
    /// Builds the sets of `blocks` (of `model`, the controller's model) from one
    /// [`PhysicalSet`] per block. Errors name the block and what is allowed.
    pub fn new(model: &Model, blocks: &[ParameterBlock], sets: &[PhysicalSet]) -> Result<Self> {
        if sets.len() != blocks.len() {
            return Err(ControlError::Dimension {
                what: "physical sets (one per parameter block)",
                expected: blocks.len().to_string(),
                got: sets.len().to_string(),
            });
        }
        let mut data = Data::new(model);
        let zeros = vec![0.0; model.nq()];
        let mut out = Vec::with_capacity(blocks.len());
        let mut offsets = Vec::with_capacity(blocks.len());
        let mut len = 0;
        for (b, s) in blocks.iter().zip(sets) {
            b.validate(model)?;
            offsets.push(len);
            len += b.len();
            out.push(build(model, &mut data, &zeros, b, s)?);
        }
        Ok(Self {
            blocks: out,
            offsets,
            len,
            data,
            zeros,
        })
    }

    /// The plain physical set of every block ([`PhysicalSet::physical`]).
    pub fn physical(model: &Model, blocks: &[ParameterBlock]) -> Result<Self> {
        let sets: Vec<PhysicalSet> = blocks.iter().map(PhysicalSet::physical).collect();
        Self::new(model, blocks, &sets)
    }

    /// The per-block constraints.
    pub fn blocks(&self) -> &[BlockConstraints] {
        &self.blocks
    }
    /// Offset of each block in `p`.
    pub fn offsets(&self) -> &[usize] {
        &self.offsets
    }
    /// Number of parameters.
    pub fn len(&self) -> usize {
        self.len
    }
    /// Whether there are no parameters.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Whether the whole parameter vector `p` lies in the set (every block inside, up to
    /// round-off); no allocation.
    pub fn contains(&self, p: &[f64]) -> bool {
        p.len() == self.len
            && self
                .blocks
                .iter()
                .zip(&self.offsets)
                .all(|(b, &o)| b.contains(&p[o..o + b.len()]))
    }

    /// The violated constraints of `p`, as `<block>: <constraint>` (empty if inside).
    pub fn violations(&self, p: &[f64]) -> Vec<String> {
        if p.len() != self.len {
            return vec![format!(
                "{} parameters given, the plant has {}",
                p.len(),
                self.len
            )];
        }
        self.blocks
            .iter()
            .zip(&self.offsets)
            .flat_map(|(b, &o)| {
                b.violations(&p[o..o + b.len()])
                    .into_iter()
                    .map(move |v| format!("{}: {v}", b.name()))
            })
            .collect()
    }

    /// Recomputes the geometry-dependent rows (centre-of-mass boxes of paper bodies) after
    /// the controller's model moved its tetrahedron frames; no allocation.
    pub fn refresh_geometry(&mut self, model: &Model) -> Result<()> {
        for b in &mut self.blocks {
            b.refresh_geometry(model, &mut self.data, &self.zeros)?;
        }
        Ok(())
    }
}

/// Positions of the four vertex frames in the frame of `body` (they move rigidly with it);
/// `zeros` is a configuration (any: the vertices are rigid on the body).
fn vertex_positions(
    model: &Model,
    data: &mut Data,
    zeros: &[f64],
    body: usize,
    vertices: &[usize; 4],
) -> Result<[Vector3<f64>; 4]> {
    forward_kinematics(model, data, zeros)?;
    let pose = data
        .body_pose(body)
        .copied()
        .unwrap_or_else(iorac_dynamics::Pose::identity);
    let mut out = [Vector3::zeros(); 4];
    for (k, &v) in vertices.iter().enumerate() {
        let world = frame_pose(model, data, v)?.translation;
        out[k] = pose.rotation.transpose() * (world - pose.translation);
    }
    Ok(out)
}

/// Writes the six centre-of-mass rows (starting at row `row0`) of a tetrahedron body with
/// the mass at column 0 and the weights `c1..c3` at `first..first + 3`:
/// `m (v4_k - hi_k) + sum_j c_j (v_j - v_4)_k <= 0` and
/// `m (lo_k - v4_k) - sum_j c_j (v_j - v_4)_k <= 0`.
#[allow(clippy::needless_range_loop)]
fn write_tetrahedron_box_rows(
    rows: &mut DMatrix<f64>,
    row0: usize,
    first: usize,
    v: &[Vector3<f64>; 4],
    b: &AxisBox,
) {
    for k in 0..3 {
        let up = row0 + 2 * k;
        let lo = up + 1;
        rows[(up, 0)] = v[3][k] - b.upper[k];
        rows[(lo, 0)] = b.lower[k] - v[3][k];
        for j in 0..3 {
            let d = v[j][k] - v[3][k];
            rows[(up, first + j)] = d;
            rows[(lo, first + j)] = -d;
        }
    }
}

fn check_box(block: &str, what: &str, b: &AxisBox) -> Result<()> {
    for k in 0..3 {
        if !(b.lower[k].is_finite() && b.upper[k].is_finite() && b.lower[k] < b.upper[k]) {
            return Err(ControlError::Set {
                block: block.into(),
                message: format!(
                    "{what}: axis {} has lower {} and upper {}; both must be finite with lower < upper (m)",
                    ["x", "y", "z"][k],
                    b.lower[k],
                    b.upper[k]
                ),
            });
        }
    }
    Ok(())
}

fn check_minimum_mass(block: &str, m: f64) -> Result<()> {
    if m.is_finite() && m >= 0.0 {
        Ok(())
    } else {
        Err(ControlError::Set {
            block: block.into(),
            message: format!("minimum_mass = {m}; it must be finite and >= 0 (kg)"),
        })
    }
}

const AXES: [&str; 3] = ["x", "y", "z"];

fn build(
    model: &Model,
    data: &mut Data,
    zeros: &[f64],
    block: &ParameterBlock,
    spec: &PhysicalSet,
) -> Result<BlockConstraints> {
    let name = block.name().to_string();
    let n = block.len();
    let bad = |m: String| ControlError::Set {
        block: name.clone(),
        message: m,
    };
    let mismatch = || {
        bad(format!(
            "a '{}' set does not fit a block of this kind; allowed: {}",
            spec.name(),
            match block {
                ParameterBlock::PaperBody { .. } => "paper_body, box, unconstrained",
                ParameterBlock::PaperBodyFullInertia { .. } =>
                    "paper_body_full, box, unconstrained",
                ParameterBlock::RigidBody { .. } => "rigid_body, box, unconstrained",
                ParameterBlock::JointDamping { .. } => "damping, box, unconstrained",
                ParameterBlock::Bmflc { .. } => "box, unconstrained",
            }
        ))
    };
    let mut out = BlockConstraints {
        name: name.clone(),
        set: spec.clone(),
        len: n,
        rows: DMatrix::zeros(0, n),
        bounds: DVector::zeros(0),
        row_names: Vec::new(),
        lmi: None,
        entry_box: None,
        interior: None,
        vertices: None,
        body: None,
    };
    match (spec, block) {
        (PhysicalSet::Unconstrained, _) => {}
        (PhysicalSet::Box { lower, upper }, _) => {
            if lower.len() != n || upper.len() != n {
                return Err(bad(format!(
                    "box bounds have {} lower and {} upper values; the block has {n} parameters",
                    lower.len(),
                    upper.len()
                )));
            }
            for k in 0..n {
                if lower[k].is_nan() || upper[k].is_nan() || lower[k] > upper[k] {
                    return Err(bad(format!(
                        "parameter {k}: lower {} and upper {}; need lower <= upper (infinite bounds are allowed)",
                        lower[k], upper[k]
                    )));
                }
            }
            entry_box_rows(&mut out, lower, upper);
        }
        (PhysicalSet::Damping { maximum }, ParameterBlock::JointDamping { .. }) => {
            let upper = match maximum {
                None => vec![f64::INFINITY; n],
                Some(m) => {
                    if m.len() != n {
                        return Err(bad(format!(
                            "{} maximum dampings given; the block has {n} coordinates",
                            m.len()
                        )));
                    }
                    if let Some(k) = m.iter().position(|d| d.is_nan() || *d < 0.0) {
                        return Err(bad(format!(
                            "maximum damping {k} is {}; it must be >= 0 (N m s/rad, may be infinite)",
                            m[k]
                        )));
                    }
                    m.clone()
                }
            };
            entry_box_rows(&mut out, &vec![0.0; n], &upper);
        }
        (
            PhysicalSet::PaperBody {
                minimum_mass,
                centre_of_mass,
            },
            ParameterBlock::PaperBody { body, vertices, .. },
        )
        | (
            PhysicalSet::PaperBodyFullInertia {
                minimum_mass,
                centre_of_mass,
            },
            ParameterBlock::PaperBodyFullInertia { body, vertices, .. },
        ) => {
            let full = matches!(block, ParameterBlock::PaperBodyFullInertia { .. });
            let geometry = Geometry {
                model,
                data,
                zeros,
                body: *body,
                vertices,
            };
            let (first, triangle_rows) = if full { (7, 0) } else { (4, 3) };
            tetrahedron_body_rows(
                &mut out,
                geometry,
                *minimum_mass,
                centre_of_mass,
                first,
                triangle_rows,
            )?;
            if !full {
                let base = out.rows.nrows() - 3;
                let moments = ["phi_xx", "phi_yy", "phi_zz"];
                for i in 0..3 {
                    let (j, k) = ((i + 1) % 3, (i + 2) % 3);
                    out.rows[(base + i, 1 + i)] = 1.0;
                    out.rows[(base + i, 1 + j)] = -1.0;
                    out.rows[(base + i, 1 + k)] = -1.0;
                    out.row_names.push(format!(
                        "triangle inequality {} <= {} + {}",
                        moments[i], moments[j], moments[k]
                    ));
                }
                return Ok(out);
            }
            // Sigma(I) = tr(I)/2 1 - I on the tensor entries [I_xx, I_xy, I_xz, I_yy, I_yz,
            // I_zz] at 1..7, padded to 4x4 with a unit entry.
            let mut constant = Matrix4::zeros();
            constant[(3, 3)] = 1.0;
            let mut basis = vec![Matrix4::zeros(); n];
            for (k, (r, c)) in [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)]
                .into_iter()
                .enumerate()
            {
                let mut e = Matrix3::zeros();
                e[(r, c)] = 1.0;
                e[(c, r)] = 1.0;
                let sigma = second_moment_of_rotational_inertia(&e);
                basis[1 + k].fixed_view_mut::<3, 3>(0, 0).copy_from(&sigma);
            }
            out.lmi = Some(Lmi { constant, basis });
            let mut interior = vec![0.0; n];
            if !fill_full_inertia_interior(&out, *minimum_mass, &mut interior) {
                return Err(bad(
                    "the set has no interior point (centre-of-mass box and tetrahedron)".into(),
                ));
            }
            out.interior = Some(interior);
        }
        (
            PhysicalSet::RigidBody {
                minimum_mass,
                centre_of_mass,
                mass_region,
            },
            ParameterBlock::RigidBody { .. },
        ) => {
            check_minimum_mass(&name, *minimum_mass)?;
            let mut rows: Vec<[f64; RIGID_BODY_PARAMETERS]> = Vec::new();
            let mut bounds = Vec::new();
            let mut e = [0.0; RIGID_BODY_PARAMETERS];
            e[0] = -1.0;
            rows.push(e);
            bounds.push(-minimum_mass);
            out.row_names.push(format!("mass >= {minimum_mass} kg"));
            if let Some(b) = centre_of_mass {
                check_box(&name, "centre_of_mass", b)?;
                for (k, axis) in AXES.iter().enumerate() {
                    let mut up = [0.0; RIGID_BODY_PARAMETERS];
                    up[1 + k] = 1.0;
                    up[0] = -b.upper[k];
                    rows.push(up);
                    bounds.push(0.0);
                    out.row_names
                        .push(format!("centre of mass {axis} <= {} m", b.upper[k]));
                    let mut lo = [0.0; RIGID_BODY_PARAMETERS];
                    lo[1 + k] = -1.0;
                    lo[0] = b.lower[k];
                    rows.push(lo);
                    bounds.push(0.0);
                    out.row_names
                        .push(format!("centre of mass {axis} >= {} m", b.lower[k]));
                }
            }
            match mass_region {
                None => {}
                Some(MassRegion::Ellipsoid(el)) => {
                    for (k, axis) in AXES.iter().enumerate() {
                        if !(el.semi_axes[k].is_finite()
                            && el.semi_axes[k] > 0.0
                            && el.centre[k].is_finite())
                        {
                            return Err(bad(format!(
                                "mass_region ellipsoid: axis {axis} has centre {} and semi-axis {}; need finite values and a semi-axis > 0 (m)",
                                el.centre[k], el.semi_axes[k]
                            )));
                        }
                    }
                    // Q = [[-S^-1, S^-1 c], [c^T S^-1, 1 - c^T S^-1 c]], S = diag(r^2);
                    // tr(Q J) >= 0 <=> -adjoint(Q) . pi <= 0
                    let mut q = Matrix4::zeros();
                    let mut tail = 1.0;
                    for k in 0..3 {
                        let s_inv = 1.0 / (el.semi_axes[k] * el.semi_axes[k]);
                        q[(k, k)] = -s_inv;
                        q[(k, 3)] = s_inv * el.centre[k];
                        q[(3, k)] = s_inv * el.centre[k];
                        tail -= s_inv * el.centre[k] * el.centre[k];
                    }
                    q[(3, 3)] = tail;
                    let a = pseudo_inertia_adjoint(&q);
                    rows.push(a.map(|v| -v));
                    bounds.push(0.0);
                    out.row_names
                        .push("all mass inside the ellipsoid (tr(Q J) >= 0)".into());
                }
                Some(MassRegion::Box(b)) => {
                    check_box(&name, "mass_region box", b)?;
                    for k in 0..3 {
                        let c = 0.5 * (b.lower[k] + b.upper[k]);
                        let r = 0.5 * (b.upper[k] - b.lower[k]);
                        // <Q_k, J> = (r^2 - c^2) m + 2 c h_k - Sigma_kk >= 0
                        let mut q = Matrix4::zeros();
                        q[(k, k)] = -1.0;
                        q[(k, 3)] = c;
                        q[(3, k)] = c;
                        q[(3, 3)] = r * r - c * c;
                        let a = pseudo_inertia_adjoint(&q);
                        rows.push(a.map(|v| -v));
                        bounds.push(0.0);
                        out.row_names.push(format!(
                            "mass between the {} faces of the box (second moment)",
                            AXES[k]
                        ));
                    }
                }
            }
            out.rows = DMatrix::from_fn(rows.len(), n, |i, j| rows[i][j]);
            out.bounds = DVector::from_vec(bounds);
            out.lmi = Some(Lmi {
                constant: Matrix4::zeros(),
                basis: (0..RIGID_BODY_PARAMETERS)
                    .map(pseudo_inertia_basis)
                    .collect(),
            });
            let interior = rigid_body_interior(&out, *minimum_mass, centre_of_mass, mass_region)
                .ok_or_else(|| {
                    bad("the set has no interior point: the centre-of-mass box and the mass region do not overlap".into())
                })?;
            out.interior = Some(interior);
        }
        _ => return Err(mismatch()),
    }
    Ok(out)
}

fn entry_box_rows(out: &mut BlockConstraints, lower: &[f64], upper: &[f64]) {
    let n = out.len;
    let mut rows = Vec::new();
    let mut bounds = Vec::new();
    for k in 0..n {
        if upper[k].is_finite() {
            let mut r = vec![0.0; n];
            r[k] = 1.0;
            rows.push(r);
            bounds.push(upper[k]);
            out.row_names.push(format!("parameter {k} <= {}", upper[k]));
        }
        if lower[k].is_finite() {
            let mut r = vec![0.0; n];
            r[k] = -1.0;
            rows.push(r);
            bounds.push(-lower[k]);
            out.row_names.push(format!("parameter {k} >= {}", lower[k]));
        }
    }
    out.rows = DMatrix::from_fn(rows.len(), n, |i, j| rows[i][j]);
    out.bounds = DVector::from_vec(bounds);
    out.entry_box = Some((lower.to_vec(), upper.to_vec()));
}

/// Where a paper body's tetrahedron is: the model, a workspace, a configuration, the body
/// and the vertex frames.
struct Geometry<'a> {
    model: &'a Model,
    data: &'a mut Data,
    zeros: &'a [f64],
    body: usize,
    vertices: &'a [usize; 4],
}

/// The rows of either paper-body form: `m >= m_min` (row 0), the optional centre-of-mass box
/// (rows 1..7, weights `c1..c3` at `first..first + 3`), then `extra` rows left zero.
fn tetrahedron_body_rows(
    out: &mut BlockConstraints,
    geometry: Geometry,
    minimum_mass: f64,
    centre_of_mass: &Option<AxisBox>,
    first: usize,
    extra: usize,
) -> Result<()> {
    check_minimum_mass(&out.name, minimum_mass)?;
    let m = 1 + if centre_of_mass.is_some() { 6 } else { 0 } + extra;
    out.rows = DMatrix::zeros(m, out.len);
    out.bounds = DVector::zeros(m);
    out.rows[(0, 0)] = -1.0;
    out.bounds[0] = -minimum_mass;
    out.row_names.push(format!("mass >= {minimum_mass} kg"));
    let Some(b) = centre_of_mass else {
        return Ok(());
    };
    check_box(&out.name, "centre_of_mass", b)?;
    let v = vertex_positions(
        geometry.model,
        geometry.data,
        geometry.zeros,
        geometry.body,
        geometry.vertices,
    )?;
    let d = Matrix3::from_columns(&[v[0] - v[3], v[1] - v[3], v[2] - v[3]]);
    let scale = d.norm().powi(3).max(f64::MIN_POSITIVE);
    if d.determinant().abs() <= 1e-9 * scale {
        return Err(ControlError::Set {
            block: out.name.clone(),
            message: "centre_of_mass box: the load tetrahedron is degenerate (its four vertices lie in a plane), so its weights cannot place the centre of mass in a box".into(),
        });
    }
    write_tetrahedron_box_rows(&mut out.rows, 1, first, &v, b);
    for (k, axis) in AXES.iter().enumerate() {
        out.row_names
            .push(format!("centre of mass {axis} <= {} m", b.upper[k]));
        out.row_names
            .push(format!("centre of mass {axis} >= {} m", b.lower[k]));
    }
    out.vertices = Some(*geometry.vertices);
    out.body = Some(geometry.body);
    Ok(())
}

/// Whether `x` satisfies the block's constraints strictly (linear rows with a margin and
/// the LMI positive definite).
fn strictly_inside(out: &BlockConstraints, x: &[f64]) -> bool {
    (0..out.rows.nrows()).all(|i| {
        let v: f64 = (0..out.len).map(|j| out.rows[(i, j)] * x[j]).sum();
        v < out.bounds[i] - 1e-9 * (1.0 + out.bounds[i].abs())
    }) && out
        .lmi
        .as_ref()
        .is_none_or(|l| l.value(x).cholesky().is_some())
}

/// A strictly feasible full-inertia paper body into `x`: mass `max(2 m_min, m_min + 1)`,
/// isotropic inertia, weights placing the centre of mass at the box centre (or the
/// tetrahedron's centroid); `false` if that point is not strictly inside. No allocation.
fn fill_full_inertia_interior(out: &BlockConstraints, minimum_mass: f64, x: &mut [f64]) -> bool {
    let m = (2.0 * minimum_mass).max(minimum_mass + 1.0);
    x.iter_mut().for_each(|v| *v = 0.0);
    x[0] = m;
    for k in [1, 4, 6] {
        x[k] = 0.1 * m;
    }
    x[7] = 0.25 * m;
    x[8] = 0.25 * m;
    x[9] = 0.25 * m;
    if out.rows.nrows() > 1 {
        // rows 1..7: m (v4_k - hi_k) + D_k c <= 0 and m (lo_k - v4_k) - D_k c <= 0, so D_k c
        // lies in [m (lo_k - v4_k), m (hi_k - v4_k)]; take the middle
        let mut d = Matrix3::zeros();
        let mut rhs = Vector3::zeros();
        for k in 0..3 {
            let up = 1 + 2 * k;
            for j in 0..3 {
                d[(k, j)] = out.rows[(up, 7 + j)];
            }
            rhs[k] = m * 0.5 * (out.rows[(up + 1, 0)] - out.rows[(up, 0)]);
        }
        let Some(c) = d.lu().solve(&rhs) else {
            return false;
        };
        x[7] = c[0];
        x[8] = c[1];
        x[9] = c[2];
    }
    strictly_inside(out, x)
}

/// A strictly feasible rigid body: a mass `max(2 m_min, m_min + 1)` spread isotropically
/// (radius `s`) about a centre inside every box/region, `s` shrunk until every constraint
/// holds strictly.
fn rigid_body_interior(
    out: &BlockConstraints,
    minimum_mass: f64,
    centre_of_mass: &Option<AxisBox>,
    mass_region: &Option<MassRegion>,
) -> Option<Vec<f64>> {
    let m = (2.0 * minimum_mass).max(minimum_mass + 1.0);
    let centre: Vector3<f64> = match (centre_of_mass, mass_region) {
        (_, Some(MassRegion::Ellipsoid(e))) => Vector3::from(e.centre),
        (Some(a), Some(MassRegion::Box(b))) => {
            Vector3::from_fn(|k, _| 0.5 * (a.lower[k].max(b.lower[k]) + a.upper[k].min(b.upper[k])))
        }
        (None, Some(MassRegion::Box(b))) => {
            Vector3::from_fn(|k, _| 0.5 * (b.lower[k] + b.upper[k]))
        }
        (Some(a), None) => Vector3::from_fn(|k, _| 0.5 * (a.lower[k] + a.upper[k])),
        (None, None) => Vector3::zeros(),
    };
    let mut s = 0.1;
    for _ in 0..60 {
        let sigma = (centre * centre.transpose() + Matrix3::identity() * (s * s)) * m;
        let mut j = Matrix4::zeros();
        j.fixed_view_mut::<3, 3>(0, 0).copy_from(&sigma);
        for k in 0..3 {
            j[(k, 3)] = m * centre[k];
            j[(3, k)] = m * centre[k];
        }
        j[(3, 3)] = m;
        let x = parameters_of_pseudo_inertia(&j).to_vec();
        if strictly_inside(out, &x) {
            return Some(x);
        }
        s *= 0.5;
    }
    None
}
