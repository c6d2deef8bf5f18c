//! Spec tawe.md §10-11 and est. §1.11, §2.3-2.5: the TAWE controller, IO-RAC (paper
//! Eqs. 14-16) on the reduced 2-DOF model `q_r = [theta_RUD, theta_FE]` of the closed chain,
//! with three adaptive blocks (hand inertia and load tetrahedron, 10; joint damping, 9;
//! BMFLC, 2 x 2 eta) and, in the WKI runs, the wrist kinematics of the controller's model
//! taken from the identification filter:
//!
//! * the constraint map `T` and its exact rate `Tdot` are evaluated on the controller's
//!   model at the controller's full state (`q_hat`: wrist angles from the filter, exoskeleton
//!   joints from the encoders), with `qdot = T qdot_r`;
//! * in the WKI runs the SP row of the constraint Jacobian is supplemental Eq. 25 with the
//!   filter's `c_w` (or `Δt`, reference defect D3), and the wrist geometry `d0, d1, mu0`
//!   of the controller's model follows the filter: the joint and frame placements of the
//!   wrist base and of the hand are moved in place (no allocation) when the estimate has
//!   moved by more than a tolerance since the last update;
//! * the motor command is `u = (T^T J_motor^T)^-1 u_c` (Eq. 2), `J_w = s J_u,r(q_0)` is fixed
//!   at the initial configuration (the reference re-evaluates it at every step).

use std::path::Path;

use iorac_control::{
    Controller, CoriolisMode, DampingVelocity, Feedback, Gains, ParameterBlock, PlantModel,
    ReducedPlant, TreePlant,
};
use iorac_dynamics::model_file::{build_constraints, build_model, ModelFile};
use iorac_dynamics::urdf::rotation_from_rpy;
use iorac_dynamics::Pose;
use iorac_dynamics::{
    tangent_basis, Coincidence, ConstraintSet, DynamicsError, Factorisation, FrameCoincidence,
    JointConstraint, Model, ReducedData, Reduction,
};
use iorac_estimation::quaternion::{angle_between, euler_from_quaternion};
use iorac_estimation::wki::WristGeometry;
use nalgebra::{DMatrix, DVector, Vector3};

use super::input_map::InputMap;
use super::plant::WristCoordinates;
use super::sp_coupling::{CouplingGain, IdentifiedSpCoupling};

/// Errors of the controller side.
#[derive(Debug, thiserror::Error)]
pub enum ControlSideError {
    /// The controller's model failed.
    #[error("controller model: {0}")]
    Dynamics(#[from] DynamicsError),
    /// The control law failed.
    #[error("controller: {0}")]
    Control(#[from] iorac_control::ControlError),
}

/// Where the controller's wrist kinematics come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kinematics {
    /// The model file's (true) geometry and SP coupling (Fig. 6 a-c).
    Known,
    /// Geometry and the Eq. 25 SP coupling from the WKI filter (Fig. 6 d-f).
    Identified,
}

/// The BMFLC block (supplemental Eqs. 28-30, est. §2.1-2.2).
#[derive(Clone, Debug, PartialEq)]
pub struct BmflcSettings {
    /// Frequencies (Hz).
    pub frequencies_hz: Vec<f64>,
    /// `[sin(w t); cos(w t)]` (Eq. 29) or the reference's time-less regressor (est. D1).
    pub time_in_regressor: bool,
    /// Adaptation gain `Gamma_3^-1` (scalar times I).
    pub gamma: f64,
}

/// Gains and blocks of the TAWE controller (spec tawe.md §10.1, est. §2.2-2.5).
#[derive(Clone, Debug, PartialEq)]
pub struct ControllerSettings {
    /// K1 (scalar times I2).
    pub k1: f64,
    /// K2 (scalar times I2).
    pub k2: f64,
    /// K3 (scalar times I2).
    pub k3: f64,
    /// c1.
    pub c1: f64,
    /// c2.
    pub c2: f64,
    /// `J_w = jw_scale J_u,r(q_0)`.
    pub jw_scale: f64,
    /// `Gamma_1^-1` diagonal over the hand block `[m, I_xx, I_xy, I_xz, I_yy, I_yz, I_zz,
    /// c1, c2, c3]`.
    pub gamma_hand: [f64; 10],
    /// `Gamma_2^-1` (scalar times I9).
    pub gamma_damping: f64,
    /// The BMFLC block, if any.
    pub bmflc: Option<BmflcSettings>,
    /// Velocity of the damping block (est. D4).
    pub damping_velocity: DampingVelocity,
    /// Largest change of `d0`, `d1` (m) or of `mu0` (rad) before the wrist placements of the
    /// controller's model are moved to the filter's geometry (identified kinematics only).
    pub geometry_tolerance: f64,
}

impl Default for ControllerSettings {
    /// The reference settings (spec tawe.md §10.1, est. §2.2): c1 = 2, K1 = 4 I, K2 = 0.25 I,
    /// K3 = 2 I, J_w = 0.5 J_u, Gamma_1^-1 = diag(1, 0.1 x6, 1 x3), Gamma_2^-1 = 10 I, no
    /// BMFLC, estimated damping velocities, geometry tolerance 1e-6.
    fn default() -> Self {
        Self {
            k1: 4.0,
            k2: 0.25,
            k3: 2.0,
            c1: 2.0,
            c2: 2.0,
            jw_scale: 0.5,
            gamma_hand: [1.0, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 1.0, 1.0, 1.0],
            gamma_damping: 10.0,
            bmflc: None,
            damping_velocity: DampingVelocity::Reduced,
            geometry_tolerance: 1e-6,
        }
    }
}

/// The controller's model with its constraint set, reduction and workspace.
#[derive(Clone, Debug)]
struct ModelParts {
    model: Model,
    reduction: Reduction,
    rd: ReducedData,
}

/// The TAWE controller (module doc).
#[derive(Clone, Debug)]
pub struct TaweController {
    kinematics: Kinematics,
    settings: ControllerSettings,
    parts: ModelParts,
    controller: Controller<ReducedPlant>,
    inputs: InputMap,
    wrist: WristCoordinates,
    independent: [usize; 2],
    coupling: CouplingGain,
    geometry: Option<WristGeometry>,
    geometry_updates: usize,
    motor_jacobian: DMatrix<f64>,
    qdot_full: Vec<f64>,
    q_r: [f64; 2],
    rate: MapRate,
}

/// Workspace of `Tdot = [0; -J_rho^-1 Jdot T]` (spec tawe.md §9) after `T` was evaluated:
/// reuses the constraint Jacobian of that evaluation instead of computing it again.
#[derive(Clone, Debug)]
struct MapRate {
    lu: DMatrix<f64>,
    rhs: DMatrix<f64>,
    pivots: Vec<usize>,
    t_dot: DMatrix<f64>,
}

impl MapRate {
    fn new(n: usize, nd: usize, nr: usize) -> Self {
        Self {
            lu: DMatrix::zeros(nd, nd),
            rhs: DMatrix::zeros(nd, nr),
            pivots: vec![0; nd],
            t_dot: DMatrix::zeros(n, nr),
        }
    }

    /// `Tdot` at `(q, qdot)`; `rd` must hold `T(q)` and `J(q)` of [`tangent_basis`].
    // Index loops are the natural form of the elimination.
    #[allow(clippy::needless_range_loop)]
    fn evaluate(
        &mut self,
        model: &Model,
        reduction: &Reduction,
        rd: &mut ReducedData,
        q: &[f64],
        qdot: &[f64],
    ) -> Result<(), DynamicsError> {
        {
            let (data, cdata) = rd.parts_mut();
            reduction
                .constraints()
                .jacobian_derivative(model, data, cdata, q, qdot)?;
        }
        let dep = reduction.dependent();
        let nd = dep.len();
        let nr = reduction.nr();
        let t = rd.tangent_basis();
        let cd = rd.constraint_data();
        let j = cd.jacobian();
        let jd = cd.jacobian_derivative();
        for row in 0..nd {
            for (col, &c) in dep.iter().enumerate() {
                self.lu[(row, col)] = j[(row, c)];
            }
            for k in 0..nr {
                self.rhs[(row, k)] = (0..model.nq()).map(|c| jd[(row, c)] * t[(c, k)]).sum();
            }
        }
        // LU with partial pivoting of J_rho, then X = J_rho^-1 (Jdot T).
        let scale = self.lu.amax().max(f64::MIN_POSITIVE);
        for col in 0..nd {
            let (mut best, mut pivot) = (0.0, col);
            for row in col..nd {
                if self.lu[(row, col)].abs() > best {
                    best = self.lu[(row, col)].abs();
                    pivot = row;
                }
            }
            if best <= 1e-12 * scale {
                return Err(DynamicsError::SingularConstraintJacobian {
                    column: col,
                    coordinate: model
                        .coordinate_body(dep[col])
                        .map(|b| model.bodies()[b].joint.name.clone())
                        .unwrap_or_default(),
                    value: best,
                });
            }
            self.pivots[col] = pivot;
            if pivot != col {
                self.lu.swap_rows(col, pivot);
                self.rhs.swap_rows(col, pivot);
            }
            for row in col + 1..nd {
                let f = self.lu[(row, col)] / self.lu[(col, col)];
                self.lu[(row, col)] = f;
                for k in col + 1..nd {
                    self.lu[(row, k)] -= f * self.lu[(col, k)];
                }
                for k in 0..nr {
                    self.rhs[(row, k)] -= f * self.rhs[(col, k)];
                }
            }
        }
        for k in 0..nr {
            for row in (0..nd).rev() {
                let mut x = self.rhs[(row, k)];
                for c in row + 1..nd {
                    x -= self.lu[(row, c)] * self.rhs[(c, k)];
                }
                self.rhs[(row, k)] = x / self.lu[(row, row)];
            }
        }
        self.t_dot.fill(0.0);
        for (row, &c) in dep.iter().enumerate() {
            for k in 0..nr {
                self.t_dot[(c, k)] = -self.rhs[(row, k)];
            }
        }
        Ok(())
    }
}

/// The parameter blocks of the TAWE controller on `model`.
fn blocks(
    model: &Model,
    wrist: &WristCoordinates,
    settings: &ControllerSettings,
) -> Result<Vec<ParameterBlock>, DynamicsError> {
    let vertices = [
        model.frame_index("Handmpt1Frame")?,
        model.frame_index("Handmpt2Frame")?,
        model.frame_index("Handmpt3Frame")?,
        model.frame_index("Handmpt4Frame")?,
    ];
    let mut b = vec![
        ParameterBlock::PaperBodyFullInertia {
            name: "hand".into(),
            body: model.body_index("hand_load")?,
            vertices,
        },
        ParameterBlock::JointDamping {
            name: "damping".into(),
            coordinates: (0..model.nq()).collect(),
        },
    ];
    if let Some(bm) = &settings.bmflc {
        b.push(ParameterBlock::Bmflc {
            name: "bmflc".into(),
            coordinates: vec![wrist.rud, wrist.fe],
            frequencies: bm
                .frequencies_hz
                .iter()
                .map(|f| f * std::f64::consts::TAU)
                .collect(),
            time_in_regressor: bm.time_in_regressor,
        });
    }
    Ok(b)
}

/// Writes the wrist geometry into the controller's model description: the wrist base
/// (body `wrist_rud` and frame `ArmBaseDevFrame`) at `d0` with orientation `E(mu0)`, the hand
/// IMU (frame `ArmIMU2Frame`) and the hand frame (body `hand`) at `d1` (spec tawe.md §3,
/// indices 7-12 and 27-29 of `ctrlWKI`).
pub fn apply_geometry(file: &mut ModelFile, geometry: &WristGeometry) -> Result<(), String> {
    let e = euler_from_quaternion(&geometry.mu0);
    let d0 = [geometry.d0[0], geometry.d0[1], geometry.d0[2]];
    let d1 = [geometry.d1[0], geometry.d1[1], geometry.d1[2]];
    let mut found = [false; 4];
    for b in &mut file.bodies {
        if b.name == "wrist_rud" {
            b.xyz = d0;
            b.rpy = [e[0], e[1], e[2]];
            found[0] = true;
        } else if b.name == "hand" {
            b.xyz = d1;
            found[1] = true;
        }
    }
    for f in &mut file.frames {
        if f.name == "ArmBaseDevFrame" {
            f.xyz = d0;
            f.rpy = [e[0], e[1], e[2]];
            found[2] = true;
        } else if f.name == "ArmIMU2Frame" {
            f.xyz = d1;
            found[3] = true;
        }
    }
    let names = [
        "body wrist_rud",
        "body hand",
        "frame ArmBaseDevFrame",
        "frame ArmIMU2Frame",
    ];
    match found.iter().position(|f| !f) {
        Some(i) => Err(format!(
            "the controller model has no {}; the wrist geometry cannot be set",
            names[i]
        )),
        None => Ok(()),
    }
}

impl TaweController {
    /// Builds the controller from the controller's model description (`file`, read from
    /// `source` in `base_dir`), the kinematics source, the settings, and for identified
    /// kinematics the filter's geometry and `c_w`. `q0` is the configuration at which `J_w`
    /// is fixed (model order).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        file: ModelFile,
        source: &str,
        base_dir: &Path,
        kinematics: Kinematics,
        settings: ControllerSettings,
        geometry: Option<WristGeometry>,
        c_w: f64,
        q0: &[f64],
    ) -> Result<Self, ControlSideError> {
        let coupling = CouplingGain::new(c_w);
        let geometry = match kinematics {
            Kinematics::Known => None,
            Kinematics::Identified => geometry,
        };
        let mut file = file;
        let parts = Self::build_parts(
            &mut file,
            source,
            base_dir,
            kinematics,
            geometry.as_ref(),
            &coupling,
        )?;
        let model = &parts.model;
        let wrist = WristCoordinates::of_tawe_model(model)?;
        let inputs = InputMap::of_tawe_model(model)?;
        let n = model.nq();
        let independent = [
            parts.reduction.independent()[0],
            parts.reduction.independent()[1],
        ];
        let motor_jacobian = inputs.motor_jacobian(n);
        let full = Self::tree_plant(model, &wrist, &settings)?;
        let np = full.np();
        let reduced = ReducedPlant::new(full, independent.to_vec(), 2)?
            .with_damping_velocity(settings.damping_velocity);
        // J_w = s J_u,r(q0), J_u,r = J_motor T(q0).
        let mut rd = parts.rd.clone();
        let t = tangent_basis(model, &parts.reduction, &mut rd, q0)?;
        let ju = &motor_jacobian * t;
        let mut gamma = DVector::zeros(np);
        for (i, g) in settings.gamma_hand.iter().enumerate() {
            gamma[i] = *g;
        }
        for i in 10..10 + n {
            gamma[i] = settings.gamma_damping;
        }
        if let Some(b) = &settings.bmflc {
            for i in 10 + n..np {
                gamma[i] = b.gamma;
            }
        }
        let gains = Gains {
            k1: DMatrix::from_diagonal_element(2, 2, settings.k1),
            k2: DMatrix::from_diagonal_element(2, 2, settings.k2),
            k3: DMatrix::from_diagonal_element(2, 2, settings.k3),
            c1: settings.c1,
            c2: settings.c2,
            jw: ju * settings.jw_scale,
            gamma_inv: DMatrix::from_diagonal(&gamma),
        };
        let controller = Controller::new(
            reduced,
            gains,
            Feedback::IoRac,
            &vec![0.0; np],
            vec![true; np],
        )?;
        Ok(Self {
            kinematics,
            settings,
            controller,
            inputs,
            wrist,
            independent,
            coupling,
            geometry,
            geometry_updates: 0,
            motor_jacobian,
            qdot_full: vec![0.0; n],
            q_r: [0.0; 2],
            rate: MapRate::new(n, parts.reduction.dependent().len(), 2),
            parts,
        })
    }

    fn tree_plant(
        model: &Model,
        wrist: &WristCoordinates,
        settings: &ControllerSettings,
    ) -> Result<TreePlant, ControlSideError> {
        let b = blocks(model, wrist, settings)?;
        Ok(TreePlant::new(
            model.clone(),
            b,
            CoriolisMode::Exact(Factorisation::Christoffel),
            DMatrix::identity(model.nq(), model.nq()),
        )?)
    }

    fn build_parts(
        file: &mut ModelFile,
        source: &str,
        base_dir: &Path,
        kinematics: Kinematics,
        geometry: Option<&WristGeometry>,
        coupling: &CouplingGain,
    ) -> Result<ModelParts, ControlSideError> {
        if let Some(g) = geometry {
            apply_geometry(file, g).map_err(|message| DynamicsError::ModelFile {
                location: source.to_string(),
                message,
            })?;
        }
        let model = build_model(file, source, base_dir)?;
        let (file_constraints, independent) = build_constraints(file, &model, source)?;
        let independent = independent.ok_or_else(|| DynamicsError::ModelFile {
            location: source.to_string(),
            message:
                "the controller model needs a [reduction] table (independent = [\"rud\", \"fe\"])"
                    .into(),
        })?;
        let constraints = match kinematics {
            Kinematics::Known => file_constraints,
            Kinematics::Identified => {
                let wrist = WristCoordinates::of_tawe_model(&model)?;
                let mut set = ConstraintSet::new(&model);
                set.push(FrameCoincidence::new(
                    &model,
                    "imu2_closure",
                    "ArmIMU2Frame",
                    "ExoIMU2Frame",
                    Coincidence::Full,
                )?)?;
                set.push(JointConstraint::new(
                    &model,
                    "wrist_sp_identified",
                    IdentifiedSpCoupling::new(wrist.rud, wrist.sp, wrist.fe, coupling.clone()),
                )?)?;
                set
            }
        };
        let reduction = Reduction::new(&model, constraints, &independent)?;
        let rd = ReducedData::new(&model, &reduction);
        Ok(ModelParts {
            model,
            reduction,
            rd,
        })
    }

    /// Sets the filter's `c_w` of the SP row (identified kinematics; no effect otherwise).
    pub fn set_coupling(&self, c_w: f64) {
        self.coupling.set(c_w);
    }

    /// Sets the filter's wrist geometry (identified kinematics; no effect otherwise): the
    /// wrist-base joint and frame (`d0`, `E(mu0)`) and the hand joint and IMU frame (`d1`) of
    /// the controller's model are moved in place, without allocation, when `d0`, `d1` or
    /// `mu0` moved by more than the tolerance since the last update; returns whether they were.
    pub fn set_geometry(&mut self, geometry: &WristGeometry) -> Result<bool, ControlSideError> {
        if self.kinematics == Kinematics::Known {
            return Ok(false);
        }
        let tol = self.settings.geometry_tolerance;
        if let Some(g) = &self.geometry {
            let moved = (g.d0 - geometry.d0).amax() > tol
                || (g.d1 - geometry.d1).amax() > tol
                || angle_between(&g.mu0, &geometry.mu0) > tol;
            if !moved {
                return Ok(false);
            }
        }
        let e = euler_from_quaternion(&geometry.mu0);
        let base = Pose::new(
            rotation_from_rpy(e[0], e[1], e[2]),
            Vector3::new(geometry.d0[0], geometry.d0[1], geometry.d0[2]),
        );
        let d1 = Vector3::new(geometry.d1[0], geometry.d1[1], geometry.d1[2]);
        let model = &mut self.parts.model;
        let wrist = model.body_index("wrist_rud")?;
        let hand = model.body_index("hand")?;
        let base_frame = model.frame_index("ArmBaseDevFrame")?;
        let imu2 = model.frame_index("ArmIMU2Frame")?;
        let hand_pose = Pose::new(model.bodies()[hand].placement.rotation, d1);
        let imu2_pose = Pose::new(model.frames()[imu2].placement.rotation, d1);
        model.set_body_placement(wrist, base)?;
        model.set_body_placement(hand, hand_pose)?;
        model.set_frame_placement(base_frame, base)?;
        model.set_frame_placement(imu2, imu2_pose)?;
        let full = self.controller.plant_mut().full_mut();
        full.set_body_placement(wrist, base)?;
        full.set_body_placement(hand, hand_pose)?;
        full.set_frame_placement(base_frame, base)?;
        full.set_frame_placement(imu2, imu2_pose)?;
        self.geometry = Some(*geometry);
        self.geometry_updates += 1;
        Ok(true)
    }

    /// One control instant (allocation-free):
    /// the controller's full configuration `q_full` (model order), the reduced rates
    /// `qdot_r` (RUD, FE), the reference, the control period, and for the reference
    /// defect D4 the velocity of the damping block. Returns the servo torques (u3, u4).
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &mut self,
        t: f64,
        q_full: &[f64],
        qdot_r: [f64; 2],
        r: &[f64],
        rdot: &[f64],
        rddot: &[f64],
        period: f64,
        damping_velocity: Option<&[f64]>,
    ) -> Result<[f64; 2], ControlSideError> {
        let p = &mut self.parts;
        let n = p.model.nq();
        tangent_basis(&p.model, &p.reduction, &mut p.rd, q_full)?;
        {
            let t_map = p.rd.tangent_basis();
            for i in 0..n {
                self.qdot_full[i] = t_map[(i, 0)] * qdot_r[0] + t_map[(i, 1)] * qdot_r[1];
            }
        }
        self.rate
            .evaluate(&p.model, &p.reduction, &mut p.rd, q_full, &self.qdot_full)?;
        let plant = self.controller.plant_mut();
        plant.set_state(
            q_full,
            p.rd.tangent_basis(),
            &self.rate.t_dot,
            &self.motor_jacobian,
        )?;
        if let Some(v) = damping_velocity {
            plant.set_damping_velocity(v)?;
        }
        for k in 0..2 {
            self.q_r[k] = q_full[self.independent[k]];
        }
        let out = self
            .controller
            .step(t, &self.q_r, &qdot_r, r, rdot, rddot, period)?;
        Ok([out.u[0], out.u[1]])
    }

    /// The IO-RAC controller (estimates, gains, last outputs).
    pub fn controller(&self) -> &Controller<ReducedPlant> {
        &self.controller
    }
    /// The controller's current model.
    pub fn model(&self) -> &Model {
        &self.parts.model
    }
    /// Parameter names (block order).
    pub fn parameter_names(&self) -> Vec<String> {
        self.controller.plant().parameter_names()
    }
    /// How many times the wrist placements of the controller's model were updated.
    pub fn geometry_updates(&self) -> usize {
        self.geometry_updates
    }
    /// The wrist coordinates of the controller's model.
    pub fn wrist(&self) -> WristCoordinates {
        self.wrist
    }
    /// The input map of the controller's model.
    pub fn inputs(&self) -> &InputMap {
        &self.inputs
    }
    /// The settings.
    pub fn settings(&self) -> &ControllerSettings {
        &self.settings
    }
}
