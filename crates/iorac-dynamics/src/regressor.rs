//! Paper Eqs. (3), (16): the inertial-parameter regressor `Y(q, qdot, v, a)` with
//! `Y pi = M(q) a + C(q, qdot) v + g(q)` (point weights excluded: they are known content),
//! split into its inertial part (`M a + C v`) and its gravity part (`g`).
//!
//! Columns: ten per body, in body order, parameters
//! `(m, mx, my, mz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz)` = mass, first moment `m c` and inertia
//! about the body frame origin in body axes (see [`crate::Model::parameter_names`]).

use nalgebra::{DMatrix, Vector3};

use crate::data::Data;
use crate::dynamics::{check_slotine_li_inputs, same_bits, slotine_li_pass};
use crate::error::Result;
use crate::joint_motion::JointMotion;
use crate::kinematics::update_placements;
use crate::model::Model;
use crate::spatial::{parameter_map, skew, Factorisation, Force, Motion, PARAMETERS_PER_BODY};

/// A set of a body's ten standard-parameter columns (bit `k` for column `k`, in the order
/// of the module doc): what a caller of
/// [`inverse_dynamics_and_regressor_columns`] needs of each body.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ParameterColumns(u16);

impl ParameterColumns {
    /// No column (the body's columns are zero).
    pub const NONE: Self = Self(0);
    /// All ten columns.
    pub const ALL: Self = Self((1 << PARAMETERS_PER_BODY) - 1);
    /// The columns listed; indices of 10 or more are ignored.
    pub fn from_columns(columns: &[usize]) -> Self {
        Self(
            columns
                .iter()
                .filter(|&&k| k < PARAMETERS_PER_BODY)
                .fold(0, |bits, &k| bits | 1 << k),
        )
    }
    /// Whether column `k` is in the set.
    #[inline]
    pub fn contains(self, k: usize) -> bool {
        self.0 >> k & 1 == 1
    }
    /// The columns of both sets.
    pub fn union(self, other: Self) -> Self {
        Self(self.0 | other.0)
    }
    /// Whether the set is empty.
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }
    /// Whether any of the first-moment columns (1-3) is in the set.
    #[inline]
    fn has_first_moment(self) -> bool {
        self.0 & 0b1110 != 0
    }
    /// The column indices in the set, in increasing order.
    #[inline]
    pub fn iter(self) -> impl Iterator<Item = usize> {
        let mut bits = self.0;
        std::iter::from_fn(move || {
            if bits == 0 {
                return None;
            }
            let k = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            Some(k)
        })
    }
    fn minus(self, other: Self) -> Self {
        Self(self.0 & !other.0)
    }
}

/// Which regressor columns a call computes.
#[derive(Clone, Copy)]
enum Selection<'a> {
    /// Every column of every body.
    All,
    /// Every column of the bodies with `true`, none of the others.
    Bodies(&'a [bool]),
    /// The given columns of each body.
    Columns(&'a [ParameterColumns]),
}

impl Selection<'_> {
    fn of(include: Option<&[bool]>) -> Selection<'_> {
        include.map_or(Selection::All, Selection::Bodies)
    }
    #[inline]
    fn columns(self, body: usize) -> ParameterColumns {
        match self {
            Selection::All => ParameterColumns::ALL,
            Selection::Bodies(m) if m[body] => ParameterColumns::ALL,
            Selection::Bodies(_) => ParameterColumns::NONE,
            Selection::Columns(c) => c[body],
        }
    }
}

/// Computes the inertial part `Y_I` (with `Y_I pi = M a + C v`), the gravity part `Y_g`
/// (`Y_g pi = g` without point weights) and their sum `Y`, all nq x 10 nbodies; returns `Y`.
/// Read the parts with [`Data::regressor_inertial`] and [`Data::regressor_gravity`].
#[allow(clippy::too_many_arguments)]
pub fn regressor<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    qdot: &[f64],
    v: &[f64],
    a: &[f64],
    factorisation: Factorisation,
) -> Result<&'a DMatrix<f64>> {
    regressor_subset(model, data, q, qdot, v, a, factorisation, None)
}

/// [`regressor()`] restricted to the columns of the bodies with `include[b] == true` (the
/// unknown bodies of Eq. 3); the columns of the other bodies are zero. Cheaper when few
/// bodies are unknown.
#[allow(clippy::too_many_arguments)]
pub fn regressor_subset<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    qdot: &[f64],
    v: &[f64],
    a: &[f64],
    factorisation: Factorisation,
    include: Option<&[bool]>,
) -> Result<&'a DMatrix<f64>> {
    check_inputs(model, data, [q, qdot, v, a])?;
    check_selection(model, include)?;
    update_placements(model, data, q);
    // Forward pass only.
    slotine_li_pass(model, data, qdot, v, a, factorisation, false, false, None);
    regressor_from_forward_pass(model, data, qdot, v, factorisation, Selection::of(include));
    Ok(&data.regressor)
}

/// Slotine-Li inverse dynamics `tau = M a + C v + g` (all bodies, into [`Data::tau`]) and
/// the regressor of the bodies with `include[b] == true` (into [`Data::regressor`] and its
/// parts) from one shared recursion: what a controller needs for `u_f` and `J_p` in one call.
#[allow(clippy::too_many_arguments)]
pub fn inverse_dynamics_and_regressor(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    qdot: &[f64],
    v: &[f64],
    a: &[f64],
    factorisation: Factorisation,
    include: Option<&[bool]>,
) -> Result<()> {
    check_inputs(model, data, [q, qdot, v, a])?;
    check_selection(model, include)?;
    update_placements(model, data, q);
    slotine_li_pass(model, data, qdot, v, a, factorisation, true, true, None);
    regressor_from_forward_pass(model, data, qdot, v, factorisation, Selection::of(include));
    Ok(())
}

/// [`inverse_dynamics_and_regressor`] computing, of each body `b`, only the regressor
/// columns in `columns[b]` (`columns`: one set per body); every other column is zero. The
/// wrench of a unit parameter is only formed for the columns asked for, so a controller
/// whose blocks use a few parameters of a body (paper Eq. 17: mass and principal moments)
/// pays for those.
#[allow(clippy::too_many_arguments)]
pub fn inverse_dynamics_and_regressor_columns(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    qdot: &[f64],
    v: &[f64],
    a: &[f64],
    factorisation: Factorisation,
    columns: &[ParameterColumns],
) -> Result<()> {
    check_inputs(model, data, [q, qdot, v, a])?;
    crate::error::check_len("regressor column sets", columns.len(), model.nbodies())?;
    update_placements(model, data, q);
    slotine_li_pass(model, data, qdot, v, a, factorisation, true, true, None);
    regressor_from_forward_pass(
        model,
        data,
        qdot,
        v,
        factorisation,
        Selection::Columns(columns),
    );
    Ok(())
}

/// Checks the workspace and the four joint-space vectors.
#[inline]
fn check_inputs(model: &Model, data: &Data, vectors: [&[f64]; 4]) -> Result<()> {
    data.check_matches(model)?;
    let [q, qdot, v, a] = vectors;
    check_slotine_li_inputs(model, q, qdot, v, a)
}

/// Checks the body selection (one flag per body).
fn check_selection(model: &Model, include: Option<&[bool]>) -> Result<()> {
    if let Some(m) = include {
        crate::error::check_len("body selection", m.len(), model.nbodies())?;
    }
    Ok(())
}

/// Regressor columns from the twists and accelerations of the last forward pass (its
/// rates `qdot` and `v`).
fn regressor_from_forward_pass(
    model: &Model,
    data: &mut Data,
    qdot: &[f64],
    v: &[f64],
    factorisation: Factorisation,
    selection: Selection,
) {
    let twist_reference = factorisation == Factorisation::Christoffel && same_bits(qdot, v);
    for i in 0..model.bodies.len() {
        let columns = selection.columns(i);
        if columns.is_empty() {
            continue;
        }
        // (with twist_reference the pass stored no reference twists: they are the twists)
        let reference = if twist_reference {
            &data.velocity[i]
        } else {
            &data.reference_velocity[i]
        };
        parameter_wrenches(
            factorisation,
            twist_reference,
            &data.velocity[i],
            reference,
            &data.acceleration[i],
            columns,
            &mut data.parameter_force[i],
        );
    }
    project_parameter_forces(model, data, selection);
}

/// The wrench `I(e_k) a + B(I(e_k), v) w` of each unit standard parameter `e_k` in
/// `columns`, in closed form (the wrench is linear in the parameters), into `out[k]`; the
/// other entries are left as they are. The moment of the mass wrench (`out[0].n`) and the
/// forces of the rotational-inertia wrenches (`out[4..].f`) are zero and are not written:
/// `out` holds zeros there from its creation (nothing else writes these arrays). With
/// `twist_reference` the caller guarantees the Christoffel factorisation and `w = v`: the
/// symmetric halves `(X + X) / 2` are formed once as `X` and `v x v` is left out, the same
/// numbers up to the sign of a zero.
#[inline]
pub(crate) fn parameter_wrenches(
    factorisation: Factorisation,
    twist_reference: bool,
    v: &Motion,
    w: &Motion,
    a: &Motion,
    columns: ParameterColumns,
    out: &mut [Force; PARAMETERS_PER_BODY],
) {
    if !columns.has_first_moment() {
        // Mass and rotational inertia only: no first-moment matrices.
        let (mass_force, ix, iy, iz) = match factorisation {
            Factorisation::Christoffel if twist_reference => (a.v + v.w.cross(&v.v), a.w, v.w, v.w),
            Factorisation::Christoffel => {
                let u = *a + v.cross_motion(w) * 0.5;
                let mf = u.v + (v.w.cross(&w.v) + w.w.cross(&v.v)) * 0.5;
                (mf, u.w, w.w, v.w)
            }
            Factorisation::BodyJacobian => {
                let om = v.w;
                (a.v + om.cross(&w.v), a.w + om.cross(&w.w), w.w, om)
            }
        };
        if columns.contains(0) {
            out[0].f = mass_force;
        }
        rotational_inertia_wrenches(factorisation, twist_reference, &ix, &iy, &iz, columns, out);
        return;
    }
    // Wrench of the first moment h: n = N h, f = F h; of the rotational inertia E:
    // n = E x + c x (E y) + y x (E c) pattern below.
    let (nh, fh, mass_force, ix, iy, iz) = match factorisation {
        Factorisation::Christoffel if twist_reference => {
            // the general form below with w = v, u = a
            let om = v.w;
            let nh = skew(&(-a.v + v.v.cross(&om)));
            let mut fh = skew(&a.w) + om * om.transpose();
            let d = om.dot(&om);
            for k in 0..3 {
                fh[(k, k)] -= d;
            }
            (nh, fh, a.v + om.cross(&v.v), a.w, om, om)
        }
        Factorisation::Christoffel => {
            // f = I u + 1/2 [v x* (I w) + w x* (I v)],  u = a + 1/2 v x w.
            // First moment: n = N h, f = F h with (S(a) S(b) = b a^T - (a.b) I)
            //   N = S(-u_v + 1/2 (w_v x v_w + v_v x w_w)),
            //   F = S(u_w) + 1/2 (w_w v_w^T + v_w w_w^T) - (v_w . w_w) I.
            let u = *a + v.cross_motion(w) * 0.5;
            let nh = skew(&(-u.v + (w.v.cross(&v.w) + v.v.cross(&w.w)) * 0.5));
            let mut fh = skew(&u.w) + (w.w * v.w.transpose() + v.w * w.w.transpose()) * 0.5;
            let d = v.w.dot(&w.w);
            for k in 0..3 {
                fh[(k, k)] -= d;
            }
            let mf = u.v + (v.w.cross(&w.v) + w.w.cross(&v.v)) * 0.5;
            // n(E) = E u_w + 1/2 [v_w x (E w_w) + w_w x (E v_w)]
            (nh, fh, mf, u.w, w.w, v.w)
        }
        Factorisation::BodyJacobian => {
            // n = I_o (a_w + om x w_w) + om x (I_o w_w) + h x (a_v + om x w_v)
            // f = m (a_v + om x w_v) - h x a_w - om x (h x w_w)
            let om = v.w;
            let lin = a.v + om.cross(&w.v);
            let nh = -skew(&lin);
            let mut fh = skew(&a.w) + w.w * om.transpose();
            let d = om.dot(&w.w);
            for k in 0..3 {
                fh[(k, k)] -= d;
            }
            (nh, fh, lin, a.w + om.cross(&w.w), w.w, om)
        }
    };
    out[0].f = mass_force;
    for k in 0..3 {
        out[1 + k] = Force {
            n: nh.column(k).into(),
            f: fh.column(k).into(),
        };
    }
    rotational_inertia_wrenches(factorisation, twist_reference, &ix, &iy, &iz, columns, out);
}

/// The moments of the six unit rotational-inertia parameters in `columns` (columns 4-9,
/// symmetric basis order Ixx, Ixy, Iyy, Ixz, Iyz, Izz): `n = E ix + 1/2 (iz x E iy + iy x E
/// iz)` for the Christoffel form (`E ix + iz x E iz` with `twist_reference`, where `iy =
/// iz`), `n = E ix + iz x E iy` for the body-Jacobian form.
#[inline(always)]
fn rotational_inertia_wrenches(
    factorisation: Factorisation,
    twist_reference: bool,
    ix: &Vector3<f64>,
    iy: &Vector3<f64>,
    iz: &Vector3<f64>,
    columns: ParameterColumns,
    out: &mut [Force; PARAMETERS_PER_BODY],
) {
    let all = columns == ParameterColumns::ALL;
    for k in 0..6 {
        if !all && !columns.contains(4 + k) {
            continue;
        }
        let n = match factorisation {
            Factorisation::Christoffel if twist_reference => {
                unit_inertia_times(k, ix) + cross_unit_inertia_times(k, iz, iz)
            }
            Factorisation::Christoffel => {
                unit_inertia_times(k, ix)
                    + (cross_unit_inertia_times(k, iz, iy) + cross_unit_inertia_times(k, iy, iz))
                        * 0.5
            }
            Factorisation::BodyJacobian => {
                unit_inertia_times(k, ix) + cross_unit_inertia_times(k, iz, iy)
            }
        };
        out[4 + k].n = n;
    }
}

/// `E_k x` for the unit symmetric matrix `E_k` of rotational-inertia parameter `k` (0-5:
/// Ixx, Ixy, Iyy, Ixz, Iyz, Izz; `E` has ones at `(r, c)` and `(c, r)`).
#[inline(always)]
fn unit_inertia_times(k: usize, x: &Vector3<f64>) -> Vector3<f64> {
    match k {
        0 => Vector3::new(x[0], 0.0, 0.0),
        1 => Vector3::new(x[1], x[0], 0.0),
        2 => Vector3::new(0.0, x[1], 0.0),
        3 => Vector3::new(x[2], 0.0, x[0]),
        4 => Vector3::new(0.0, x[2], x[1]),
        _ => Vector3::new(0.0, 0.0, x[2]),
    }
}

/// `a x (E_k x)` with the products by the zeros of `E_k x` left out (the same values as
/// the full cross product, up to the sign of a zero).
#[inline(always)]
fn cross_unit_inertia_times(k: usize, a: &Vector3<f64>, x: &Vector3<f64>) -> Vector3<f64> {
    match k {
        // E x = (x0, 0, 0)
        0 => Vector3::new(0.0, a[2] * x[0], -(a[1] * x[0])),
        // E x = (x1, x0, 0)
        1 => Vector3::new(-(a[2] * x[0]), a[2] * x[1], a[0] * x[0] - a[1] * x[1]),
        // E x = (0, x1, 0)
        2 => Vector3::new(-(a[2] * x[1]), 0.0, a[0] * x[1]),
        // E x = (x2, 0, x0)
        3 => Vector3::new(a[1] * x[0], a[2] * x[2] - a[0] * x[0], -(a[1] * x[2])),
        // E x = (0, x2, x1)
        4 => Vector3::new(a[1] * x[1] - a[2] * x[2], -(a[0] * x[1]), a[0] * x[2]),
        // E x = (0, 0, x2)
        _ => Vector3::new(a[1] * x[2], -(a[0] * x[2]), 0.0),
    }
}

/// Maps each body's per-parameter wrenches onto the joints that support the body:
/// `Y_I[c, 10 b + k] = (S_c expressed in body b) . F_b,k`; the gravity part uses the wrench
/// `I(e_k) (0, -g_b) = (h x (-g_b), -m g_b)`, so only the mass and first-moment columns are
/// non-zero: `Y_g[c, m] = -s_v . g_b`, `Y_g[c, h] = s_w x g_b`.
fn project_parameter_forces(model: &Model, data: &mut Data, selection: Selection) {
    // Entries outside the sparsity pattern (coordinates not supporting a body, gravity
    // columns of inertia entries, bodies without weight) are zero from `Data::new` and are
    // never written, so no fill is needed; columns a previous call wrote and this one does
    // not compute are zeroed once.
    let nq = model.nq();
    for b in 0..model.bodies.len() {
        let col0 = b * PARAMETERS_PER_BODY;
        let columns = selection.columns(b);
        let stale = data.regressor_written[b].minus(columns);
        if !stale.is_empty() {
            for &c in &model.support[b] {
                for k in stale.iter() {
                    data.regressor_inertial[(c, col0 + k)] = 0.0;
                    data.regressor_gravity[(c, col0 + k)] = 0.0;
                    data.regressor[(c, col0 + k)] = 0.0;
                }
            }
        }
        data.regressor_written[b] = columns;
        if columns.is_empty() {
            continue;
        }
        let pose_b = &data.body_in_world[b];
        let g = data.gravity_in_body[b];
        let weight = model.bodies[b].gravity_enabled;
        let own = model.bodies[b].joint.coordinate;
        let forces = &data.parameter_force[b];
        for &c in &model.support[b] {
            // Y_I's entries s . F_k of the columns and the gravity entries (columns 0-3).
            let mut yi = [0.0; PARAMETERS_PER_BODY];
            let gravity = if Some(c) == own {
                // The body's own joint: S in body axes as it is (no transforms), its
                // specialised products.
                let joint = &model.joint_motions[b];
                project_columns(columns, forces, &mut yi, |_, f| joint.dot(f));
                if weight {
                    joint_gravity_columns(joint, &g)
                } else {
                    [0.0; 4]
                }
            } else {
                // An ancestor's joint: its world twist of unit rate (about the axis through
                // o_c, or along the axis), in body-b axes at o_b.
                let bc = model.coordinate_body[c];
                let s = pose_b
                    .motion_to_child(&model.joint_motions[bc].in_world(&data.body_in_world[bc]));
                project_columns(columns, forces, &mut yi, |k, f| {
                    motion_dot_parameter_wrench(&s, k, f)
                });
                let mut gravity = [0.0; 4];
                if weight {
                    gravity[0] = -s.v.dot(&g);
                    let wg = s.w.cross(&g);
                    gravity[1..4].copy_from_slice(wg.as_slice());
                }
                gravity
            };
            write_cells(
                [
                    data.regressor_inertial.as_mut_slice(),
                    data.regressor.as_mut_slice(),
                    data.regressor_gravity.as_mut_slice(),
                ],
                c + col0 * nq,
                nq,
                columns,
                &yi,
                &gravity,
            );
        }
    }
}

/// Writes one row's cells of one body's columns: `Y_I = yi`, `Y_g = gravity` (columns
/// 0-3) and `Y = Y_I + Y_g`, into the column-major storage `[Y_I, Y, Y_g]` (`nq` rows)
/// from the flat index `first` of the body's first column on that row.
#[inline(always)]
fn write_cells(
    [inertial, full, gravity_part]: [&mut [f64]; 3],
    first: usize,
    nq: usize,
    columns: ParameterColumns,
    yi: &[f64; PARAMETERS_PER_BODY],
    gravity: &[f64; 4],
) {
    let mut write = |k: usize, yi: f64| {
        let at = first + k * nq;
        let yg = if k < 4 { gravity[k] } else { 0.0 };
        inertial[at] = yi;
        full[at] = yi + yg;
        if k < 4 {
            gravity_part[at] = yg;
        }
    };
    if columns == ParameterColumns::ALL {
        // all columns: a loop of fixed length the compiler unrolls
        for (k, &y) in yi.iter().enumerate() {
            write(k, y);
        }
    } else {
        for k in columns.iter() {
            write(k, yi[k]);
        }
    }
}

/// `out[k] = project(k, forces[k])` for each column `k` of the set.
#[inline(always)]
fn project_columns(
    columns: ParameterColumns,
    forces: &[Force; PARAMETERS_PER_BODY],
    out: &mut [f64; PARAMETERS_PER_BODY],
    project: impl Fn(usize, &Force) -> f64,
) {
    if columns == ParameterColumns::ALL {
        *out = std::array::from_fn(|k| project(k, &forces[k]));
    } else {
        for k in columns.iter() {
            out[k] = project(k, &forces[k]);
        }
    }
}

/// `s . F_k` of the parameter wrenches, with the zero halves left out: the mass wrench is
/// a force only, the rotational-inertia wrenches are moments only (the same numbers up to
/// the sign of a zero).
#[inline(always)]
fn motion_dot_parameter_wrench(s: &Motion, k: usize, force: &Force) -> f64 {
    match k {
        0 => s.v.dot(&force.f),
        1..=3 => s.dot(force),
        _ => s.w.dot(&force.n),
    }
}

/// The gravity entries `(-s_v . g, s_w x g)` of the mass and first-moment columns for the
/// motion subspace `joint` (body axes), with its specialised products.
#[inline(always)]
fn joint_gravity_columns(joint: &JointMotion, g: &Vector3<f64>) -> [f64; 4] {
    match joint {
        JointMotion::Revolute(axis) => {
            let wg = axis.cross(g);
            [-0.0, wg.x, wg.y, wg.z]
        }
        JointMotion::Prismatic(axis) => [-axis.dot(g), 0.0, 0.0, 0.0],
        JointMotion::Fixed => [0.0; 4],
    }
}

/// The per-link regressor (columns as [`Model::link_parameter_names`]: ten per body, then
/// ten per link merged into a body by [`Model::merge_fixed_links`]) from the regressor of
/// the last [`regressor()`] or [`inverse_dynamics_and_regressor`] call held in `data`,
/// written into `out` (`nq x 10 (nbodies + merged links)`). A merged link's columns are
/// its body's columns times the constant map of its placement ([`parameter_map`]):
/// `Y_link = Y_body A`, so `out * model.link_parameters() = Y * model.parameters()`.
/// The columns of a link fixed in the world are zero. No allocation.
pub fn link_regressor(model: &Model, data: &Data, out: &mut DMatrix<f64>) -> Result<()> {
    data.check_matches(model)?;
    let nq = model.nq();
    let body_columns = model.nbodies() * PARAMETERS_PER_BODY;
    let columns = body_columns + model.merged_links().len() * PARAMETERS_PER_BODY;
    crate::error::check_len("link regressor rows", out.nrows(), nq)?;
    crate::error::check_len("link regressor columns", out.ncols(), columns)?;
    let y = &data.regressor;
    for c in 0..body_columns {
        for r in 0..nq {
            out[(r, c)] = y[(r, c)];
        }
    }
    for (l, link) in model.merged_links().iter().enumerate() {
        let col0 = body_columns + l * PARAMETERS_PER_BODY;
        let Some(b) = link.body else {
            for k in 0..PARAMETERS_PER_BODY {
                for r in 0..nq {
                    out[(r, col0 + k)] = 0.0;
                }
            }
            continue;
        };
        let map = parameter_map(&link.placement);
        let body0 = b * PARAMETERS_PER_BODY;
        for k in 0..PARAMETERS_PER_BODY {
            for r in 0..nq {
                let mut s = 0.0;
                for (j, row) in map.iter().enumerate() {
                    s += y[(r, body0 + j)] * row[k];
                }
                out[(r, col0 + k)] = s;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::{cross_unit_inertia_times, parameter_wrenches, unit_inertia_times};
    use super::{ParameterColumns, PARAMETERS_PER_BODY};
    use crate::spatial::{Factorisation, Force, Motion};
    use nalgebra::{Matrix3, Vector3};

    /// A xorshift sequence of numbers in [-2, 2).
    fn numbers(mut seed: u64) -> impl FnMut() -> f64 {
        move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 4.0 - 2.0
        }
    }

    /// With `w = v` the parameter wrenches written for that case equal those of the general
    /// Christoffel form bit for bit (values without zeros, where only the sign of a zero
    /// could differ), with and without the first-moment columns.
    #[test]
    fn twist_reference_wrenches_equal_the_general_form() {
        let mut next = numbers(0x2545_f491_4f6c_dd1d);
        let mut vector = || Vector3::new(next(), next(), next());
        for _ in 0..100 {
            let v = Motion {
                w: vector(),
                v: vector(),
            };
            let a = Motion {
                w: vector(),
                v: vector(),
            };
            for columns in [
                ParameterColumns::ALL,
                ParameterColumns::from_columns(&[0, 4, 6, 9]),
            ] {
                let mut general = [Force::zero(); PARAMETERS_PER_BODY];
                let mut twist = general;
                let f = Factorisation::Christoffel;
                parameter_wrenches(f, false, &v, &v, &a, columns, &mut general);
                parameter_wrenches(f, true, &v, &v, &a, columns, &mut twist);
                for k in 0..PARAMETERS_PER_BODY {
                    let (x, y) = (&twist[k], &general[k]);
                    for (p, q) in
                        x.n.iter()
                            .chain(x.f.iter())
                            .zip(y.n.iter().chain(y.f.iter()))
                    {
                        assert!(
                            p == q && (*q == 0.0 || p.to_bits() == q.to_bits()),
                            "parameter {k}: {p} against {q}"
                        );
                    }
                }
            }
        }
    }

    /// The unit symmetric matrix of rotational-inertia parameter `k` (Ixx, Ixy, Iyy, Ixz,
    /// Iyz, Izz).
    fn unit_inertia(k: usize) -> Matrix3<f64> {
        let (r, c) = [(0, 0), (0, 1), (1, 1), (0, 2), (1, 2), (2, 2)][k];
        let mut e = Matrix3::zeros();
        e[(r, c)] = 1.0;
        e[(c, r)] = 1.0;
        e
    }

    /// The closed forms equal the full products `E_k x` and `a x (E_k x)` bit for bit (on
    /// vectors without zeros, where only the sign of a zero could differ).
    #[test]
    fn closed_forms_equal_the_full_products() {
        let mut next = numbers(0x9e37_79b9_7f4a_7c15);
        for _ in 0..200 {
            let a = Vector3::new(next(), next(), next());
            let x = Vector3::new(next(), next(), next());
            for k in 0..6 {
                let ex = unit_inertia(k) * x;
                assert_eq!(unit_inertia_times(k, &x), ex, "E_{k} x");
                let full = a.cross(&ex);
                let closed = cross_unit_inertia_times(k, &a, &x);
                for i in 0..3 {
                    assert!(
                        closed[i] == full[i]
                            && (full[i] == 0.0 || closed[i].to_bits() == full[i].to_bits()),
                        "a x E_{k} x, entry {i}: {} against {}",
                        closed[i],
                        full[i]
                    );
                }
            }
        }
    }
}
