//! Two frames on different branches coincide in position and/or orientation.

use super::*;

// ---------------------------------------------------------------------------------------
// Frame coincidence.

/// Which parts of two frames a [`FrameCoincidence`] makes coincide.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Coincidence {
    /// Position (3 rows) and orientation (3 rows).
    #[default]
    Full,
    /// Origins only (3 rows).
    Position,
    /// Orientations only (3 rows).
    Orientation,
    /// Origins in the world x-y plane only (2 rows: world x and y), for a planar mechanism
    /// moving in that plane, whose third position row vanishes identically.
    PlanarPosition,
}

impl Coincidence {
    pub(crate) fn position(self) -> bool {
        self.position_rows() > 0
    }
    /// Number of position rows (3, 2 for a planar closure, 0).
    pub(crate) fn position_rows(self) -> usize {
        match self {
            Coincidence::Full | Coincidence::Position => 3,
            Coincidence::PlanarPosition => 2,
            Coincidence::Orientation => 0,
        }
    }
    pub(crate) fn orientation(self) -> bool {
        matches!(self, Coincidence::Full | Coincidence::Orientation)
    }
}

/// Loop closure: frame `a` and frame `b`, fixed on bodies of different branches, coincide
/// (docs/models/tawe.md#constraints, rows 1-6).
///
/// * Position rows: `r = d_a - d_b` (world; only x and y for
///   [`Coincidence::PlanarPosition`]), `J = J_v,a - J_v,b`.
/// * Orientation rows: `e = mu_a ⊗ mu_b*` with the chain-propagated quaternions of
///   [`frame_quaternion`], `r = e_v` (vector part), `J = A_a J_w,a + A_b J_w,b` with
///   `A_a = 1/2 (e_w I - [e_v]x)`, `A_b = -1/2 (e_w I + [e_v]x)`. The quaternion sign matters
///   only for the sign of these rows (at closure `e = +1` or `-1`); it is continuous in `q`.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameCoincidence {
    name: String,
    frame_a: usize,
    frame_b: usize,
    kind: Coincidence,
}

/// One column of a frame Jacobian and of its time derivative (world axes).
pub(crate) struct FrameColumn {
    linear: Vector3<f64>,
    angular: Vector3<f64>,
    linear_dot: Vector3<f64>,
    angular_dot: Vector3<f64>,
}

/// World position, rotation, linear and angular velocity of a frame (placements and, for
/// the velocities, body twists current).
pub(crate) struct FrameState {
    pub(crate) position: Vector3<f64>,
    pub(crate) velocity: Vector3<f64>,
    pub(crate) angular_velocity: Vector3<f64>,
}

pub(crate) fn frame_state(model: &Model, data: &Data, frame: usize, rates: bool) -> FrameState {
    let f = &model.frames[frame];
    let position = crate::kinematics::frame_origin(data, f);
    let (velocity, angular_velocity) = match (f.body, rates) {
        (Some(b), true) => {
            let pose = &data.body_in_world[b];
            let local = f.placement.translation;
            let v = &data.velocity[b];
            (
                pose.rotation * (v.v + v.w.cross(&local)),
                pose.rotation * v.w,
            )
        }
        _ => (Vector3::zeros(), Vector3::zeros()),
    };
    FrameState {
        position,
        velocity,
        angular_velocity,
    }
}

/// Visits the non-zero columns of the Jacobian of frame `frame` and, with `rates`, of its
/// derivative: for a revolute coordinate `c` with world axis `a` through `o`,
/// `J_w = a`, `J_v = a x (p - o)`, `Jdot_w = w_c x a`, `Jdot_v = Jdot_w x (p - o) + a x (pdot - odot)`;
/// for a prismatic coordinate `J_w = 0`, `J_v = a`, `Jdot_w = 0`, `Jdot_v = w_c x a`.
pub(crate) fn frame_columns(
    model: &Model,
    data: &Data,
    frame: usize,
    rates: bool,
    mut visit: impl FnMut(usize, &FrameColumn),
) {
    let Some(body) = model.frames[frame].body else {
        return;
    };
    let s = frame_state(model, data, frame, rates);
    for &c in &model.support[body] {
        let bc = model.coordinate_body[c];
        let (axis, prismatic) = match model.bodies[bc].joint.kind {
            JointKind::Revolute { axis } => (axis, false),
            JointKind::Prismatic { axis } => (axis, true),
            JointKind::Fixed => continue,
        };
        let pose = &data.body_in_world[bc];
        let a = pose.rotation * axis;
        let d = s.position - pose.translation;
        let (linear_dot, angular_dot) = if rates {
            let v = &data.velocity[bc];
            let w = pose.rotation * v.w;
            let ad = w.cross(&a);
            if prismatic {
                (ad, Vector3::zeros())
            } else {
                let odot = pose.rotation * v.v;
                (ad.cross(&d) + a.cross(&(s.velocity - odot)), ad)
            }
        } else {
            (Vector3::zeros(), Vector3::zeros())
        };
        let column = if prismatic {
            FrameColumn {
                linear: a,
                angular: Vector3::zeros(),
                linear_dot,
                angular_dot,
            }
        } else {
            FrameColumn {
                linear: a.cross(&d),
                angular: a,
                linear_dot,
                angular_dot,
            }
        };
        visit(c, &column);
    }
}

/// Orientation error `e = mu_a ⊗ mu_b*` and its maps `A_a`, `A_b`.
pub(crate) struct OrientationError {
    e: Quaternion,
    a_a: Matrix3<f64>,
    a_b: Matrix3<f64>,
}

pub(crate) fn orientation_maps(e: Quaternion) -> (Matrix3<f64>, Matrix3<f64>) {
    let ev = Vector3::new(e[1], e[2], e[3]);
    let s = skew(&ev);
    let i = Matrix3::identity() * e[0];
    ((i - s) * 0.5, -(i + s) * 0.5)
}

impl FrameCoincidence {
    /// The closure `name` between the frames called `frame_a` and `frame_b` of `model`.
    /// Frames fixed on the same body are an error ([`DynamicsError::ClosureOnOneBody`]).
    pub fn new(
        model: &Model,
        name: &str,
        frame_a: &str,
        frame_b: &str,
        kind: Coincidence,
    ) -> Result<Self> {
        let a = model.frame_index(frame_a)?;
        let b = model.frame_index(frame_b)?;
        Self::from_indices(model, name, a, b, kind)
    }

    /// [`FrameCoincidence::new`] with frame indices.
    pub fn from_indices(
        model: &Model,
        name: &str,
        frame_a: usize,
        frame_b: usize,
        kind: Coincidence,
    ) -> Result<Self> {
        let n = model.frames.len();
        for f in [frame_a, frame_b] {
            if f >= n {
                return Err(DynamicsError::DimensionMismatch {
                    what: "frame index",
                    expected: n,
                    got: f,
                });
            }
        }
        let (fa, fb) = (&model.frames[frame_a], &model.frames[frame_b]);
        if fa.body == fb.body {
            return Err(DynamicsError::ClosureOnOneBody {
                constraint: name.to_string(),
                frame_a: fa.name.clone(),
                frame_b: fb.name.clone(),
                body: fa
                    .body
                    .map_or_else(|| "the world".to_string(), |b| model.bodies[b].name.clone()),
            });
        }
        Ok(Self {
            name: name.to_string(),
            frame_a,
            frame_b,
            kind,
        })
    }

    /// The two frames (indices).
    pub fn frames(&self) -> (usize, usize) {
        (self.frame_a, self.frame_b)
    }

    /// The coincidence kind.
    pub fn kind(&self) -> Coincidence {
        self.kind
    }

    pub(crate) fn check_model(&self, model: &Model, q: &[f64]) -> Result<()> {
        check_vector("q", q, model.nq())?;
        let n = model.frames.len();
        if self.frame_a.max(self.frame_b) >= n {
            return Err(DynamicsError::InvalidConstraint {
                constraint: self.name.clone(),
                reason: format!(
                    "frame indices {} and {} do not exist in this model ({n} frames); \
                     use the model the closure was made for",
                    self.frame_a, self.frame_b
                ),
            });
        }
        Ok(())
    }

    pub(crate) fn orientation_error(
        &self,
        model: &Model,
        data: &mut Data,
        q: &[f64],
    ) -> OrientationError {
        let fa = &model.frames[self.frame_a];
        let fb = &model.frames[self.frame_b];
        let half_angles = data.half_angle_trigonometry.as_mut_slice();
        let (qa, qb) = (
            model.frame_quaternions[self.frame_a],
            model.frame_quaternions[self.frame_b],
        );
        let mu_a = chain_quaternion(model, q, fa.body, qa, Some(&mut *half_angles));
        let mu_b = chain_quaternion(model, q, fb.body, qb, Some(half_angles));
        let e = quat_mul(mu_a, [mu_b[0], -mu_b[1], -mu_b[2], -mu_b[3]]);
        let (a_a, a_b) = orientation_maps(e);
        OrientationError { e, a_a, a_b }
    }

    /// `edot = 1/2 (w_a ⊗ e - e ⊗ w_b)` and the derivatives of `A_a`, `A_b`.
    pub(crate) fn orientation_rates(
        err: &OrientationError,
        w_a: &Vector3<f64>,
        w_b: &Vector3<f64>,
    ) -> (Matrix3<f64>, Matrix3<f64>) {
        let e = err.e;
        let ev = Vector3::new(e[1], e[2], e[3]);
        let ew_dot = 0.5 * ev.dot(&(w_b - w_a));
        let ev_dot = err.a_a * w_a + err.a_b * w_b;
        orientation_maps([ew_dot, ev_dot.x, ev_dot.y, ev_dot.z])
    }
}

impl Constraint for FrameCoincidence {
    fn name(&self) -> &str {
        &self.name
    }

    fn rows(&self) -> usize {
        self.kind.position_rows() + if self.kind.orientation() { 3 } else { 0 }
    }

    fn residual(&self, model: &Model, data: &mut Data, q: &[f64], out: &mut [f64]) -> Result<()> {
        self.check_model(model, q)?;
        check_len("closure residual", out.len(), self.rows())?;
        let mut row = 0;
        if self.kind.position() {
            update_placements(model, data, q);
            let pa = frame_state(model, data, self.frame_a, false).position;
            let pb = frame_state(model, data, self.frame_b, false).position;
            let d = pa - pb;
            row = self.kind.position_rows();
            out[..row].copy_from_slice(&d.as_slice()[..row]);
        }
        if self.kind.orientation() {
            let e = self.orientation_error(model, data, q).e;
            out[row..row + 3].copy_from_slice(&e[1..4]);
        }
        Ok(())
    }

    fn jacobian(
        &self,
        model: &Model,
        data: &mut Data,
        q: &[f64],
        mut out: DMatrixViewMut<'_, f64>,
    ) -> Result<()> {
        self.check_model(model, q)?;
        check_len("closure Jacobian rows", out.nrows(), self.rows())?;
        check_len("closure Jacobian columns", out.ncols(), model.nq())?;
        update_placements(model, data, q);
        zero_rows(&mut out);
        let err = self
            .kind
            .orientation()
            .then(|| self.orientation_error(model, data, q));
        let orow = self.kind.position_rows();
        for (frame, sign) in [(self.frame_a, 1.0), (self.frame_b, -1.0)] {
            let map = err.as_ref().map(|e| if sign > 0.0 { e.a_a } else { e.a_b });
            frame_columns(model, data, frame, false, |c, col| {
                for k in 0..orow {
                    out[(k, c)] += sign * col.linear[k];
                }
                if let Some(a) = &map {
                    let w = a * col.angular;
                    for k in 0..3 {
                        out[(orow + k, c)] += w[k];
                    }
                }
            });
        }
        Ok(())
    }

    fn jacobian_derivative(
        &self,
        model: &Model,
        data: &mut Data,
        q: &[f64],
        qdot: &[f64],
        mut out: DMatrixViewMut<'_, f64>,
    ) -> Result<()> {
        self.check_model(model, q)?;
        check_vector("qdot", qdot, model.nq())?;
        check_len("closure Jacobian derivative rows", out.nrows(), self.rows())?;
        check_len(
            "closure Jacobian derivative columns",
            out.ncols(),
            model.nq(),
        )?;
        update_placements(model, data, q);
        update_velocities(model, data, qdot);
        zero_rows(&mut out);
        let orow = self.kind.position_rows();
        let maps = if self.kind.orientation() {
            let err = self.orientation_error(model, data, q);
            let w_a = frame_state(model, data, self.frame_a, true).angular_velocity;
            let w_b = frame_state(model, data, self.frame_b, true).angular_velocity;
            let (ad_a, ad_b) = Self::orientation_rates(&err, &w_a, &w_b);
            Some([(err.a_a, ad_a), (err.a_b, ad_b)])
        } else {
            None
        };
        for (side, (frame, sign)) in [(self.frame_a, 1.0), (self.frame_b, -1.0)]
            .into_iter()
            .enumerate()
        {
            let map = maps.map(|m| m[side]);
            frame_columns(model, data, frame, true, |c, col| {
                for k in 0..orow {
                    out[(k, c)] += sign * col.linear_dot[k];
                }
                if let Some((a, ad)) = &map {
                    let w = ad * col.angular + a * col.angular_dot;
                    for k in 0..3 {
                        out[(orow + k, c)] += w[k];
                    }
                }
            });
        }
        Ok(())
    }
    /// One pass: kinematics and velocities once, one orientation error (and its rates),
    /// one visit of the Jacobian columns of each frame for `J` and `Jdot` together (the
    /// numbers of the three separate calls).
    fn evaluate(
        &self,
        model: &Model,
        data: &mut Data,
        q: &[f64],
        qdot: &[f64],
        residual: &mut [f64],
        mut jacobian: DMatrixViewMut<'_, f64>,
        mut jacobian_dot: DMatrixViewMut<'_, f64>,
    ) -> Result<()> {
        self.check_model(model, q)?;
        check_vector("qdot", qdot, model.nq())?;
        check_len("closure residual", residual.len(), self.rows())?;
        check_len("closure Jacobian rows", jacobian.nrows(), self.rows())?;
        check_len("closure Jacobian columns", jacobian.ncols(), model.nq())?;
        check_len(
            "closure Jacobian derivative rows",
            jacobian_dot.nrows(),
            self.rows(),
        )?;
        check_len(
            "closure Jacobian derivative columns",
            jacobian_dot.ncols(),
            model.nq(),
        )?;
        update_placements(model, data, q);
        update_velocities(model, data, qdot);
        let orow = self.kind.position_rows();
        if self.kind.position() {
            let pa = frame_state(model, data, self.frame_a, false).position;
            let pb = frame_state(model, data, self.frame_b, false).position;
            residual[..orow].copy_from_slice(&(pa - pb).as_slice()[..orow]);
        }
        let maps = if self.kind.orientation() {
            let err = self.orientation_error(model, data, q);
            residual[orow..orow + 3].copy_from_slice(&err.e[1..4]);
            let w_a = frame_state(model, data, self.frame_a, true).angular_velocity;
            let w_b = frame_state(model, data, self.frame_b, true).angular_velocity;
            let (ad_a, ad_b) = Self::orientation_rates(&err, &w_a, &w_b);
            Some([(err.a_a, ad_a), (err.a_b, ad_b)])
        } else {
            None
        };
        zero_rows(&mut jacobian);
        zero_rows(&mut jacobian_dot);
        for (side, (frame, sign)) in [(self.frame_a, 1.0), (self.frame_b, -1.0)]
            .into_iter()
            .enumerate()
        {
            let map = maps.map(|m| m[side]);
            frame_columns(model, data, frame, true, |c, col| {
                for k in 0..orow {
                    jacobian[(k, c)] += sign * col.linear[k];
                    jacobian_dot[(k, c)] += sign * col.linear_dot[k];
                }
                if let Some((a, ad)) = &map {
                    let w = a * col.angular;
                    let w_dot = ad * col.angular + a * col.angular_dot;
                    for k in 0..3 {
                        jacobian[(orow + k, c)] += w[k];
                        jacobian_dot[(orow + k, c)] += w_dot[k];
                    }
                }
            });
        }
        Ok(())
    }
}
