//! The controller stage of a run: paper Eqs. (14)-(16) on the controller's model, for a
//! tree (the measured joints are the controlled coordinates) or a closed chain (IO-RAC on
//! the independent coordinates of paper Eq. 23: at every control instant the constraint map
//! `T`, its rate `Tdot` and the reduced input Jacobian `J_u T` are evaluated on the
//! controller's model at its own full configuration). With an estimator the estimated
//! coordinates come from it, the identified geometry moves the controller's model in place
//! when it has changed by more than a tolerance, and the coupling row of the model follows
//! the estimator's `c_w`. The variant's adaptation options replace the paper's update law
//! when the scenario gives any, and a safety supervisor (if configured) sits between the
//! controller and the motors: it checks the measurement, limits the torque and applies the
//! safe state on a fault (see `iorac_control::supervisor`). Allocation-free after
//! construction.

use iorac_control::supervisor::{Measurement, Supervisor, SupervisorStatus};
use iorac_control::{
    supervised_step, AdaptationConfig, AnyPlant, ControlError, Controller, CoriolisMode,
    DampingVelocity, Gains, PlantModel, ReducedPlant, Reference, TreePlant,
};
use iorac_dynamics::model_file::build_constraints;
use iorac_dynamics::urdf::rotation_from_rpy;
use iorac_dynamics::{
    tangent_basis, tangent_basis_rate, DynamicsError, JointConstraint, Model, Pose, ReducedData,
    Reduction,
};
use iorac_estimation::quaternion::{angle_between, euler_from_quaternion};
use iorac_estimation::wki::WristGeometry;
use nalgebra::{DMatrix, Vector3};

use crate::scenario::description::{
    CoriolisForm, EstimatorDescription, GeometryTargets, JwRule, RunDescription,
};
use crate::wrist_estimator::WristEstimate;
use iorac_estimation::wrist_coupling::{CouplingGain, IdentifiedSpCoupling};

/// The closed-chain part of the stage: the controller's own model, its reduction and the
/// workspaces of `T`, `Tdot`.
#[derive(Clone, Debug)]
struct ClosureControl {
    model: Model,
    reduction: Reduction,
    rd: ReducedData,
    motor_jacobian: DMatrix<f64>,
    qdot_full: Vec<f64>,
}

/// How the estimate enters the controller's model.
#[derive(Clone, Debug)]
struct Identified {
    targets: GeometryTargets,
    coordinates: [usize; 3],
    tolerance: f64,
    geometry: Option<WristGeometry>,
    coupling: CouplingGain,
    updates: usize,
}

/// What the controller's sensors deliver at one control instant.
#[derive(Clone, Copy, Debug)]
pub struct Sensed<'a> {
    /// Controller time (s).
    pub t: f64,
    /// Time the measurement was taken (s; `t` when fresh).
    pub measured_at: f64,
    /// Measured configuration (model order, n).
    pub q: &'a [f64],
    /// Measured velocities (model order, n).
    pub qdot: &'a [f64],
    /// Constraint residual of a closed chain (for the supervisor's check).
    pub constraint_residual: Option<f64>,
}

/// The controller stage (module doc).
#[derive(Clone, Debug)]
pub struct ControlStage {
    controller: Controller<AnyPlant>,
    supervisor: Option<Supervisor>,
    torque: Vec<f64>,
    closure: Option<ClosureControl>,
    identified: Option<Identified>,
    controlled: Vec<usize>,
    period: f64,
    q_full: Vec<f64>,
    q_c: Vec<f64>,
    qdot_c: Vec<f64>,
}

/// The base-body placement (`mu0`, `d0` in the forearm-IMU frame, expressed in the base
/// body's parent) and the hand offset `d1` of an identified geometry.
fn placements(targets: &GeometryTargets, g: &WristGeometry) -> (Pose, Vector3<f64>) {
    let e = euler_from_quaternion(&g.mu0);
    let local = Pose::new(
        rotation_from_rpy(e[0], e[1], e[2]),
        Vector3::new(g.d0[0], g.d0[1], g.d0[2]),
    );
    (
        targets.imu_in_parent.compose(&local),
        Vector3::new(g.d1[0], g.d1[1], g.d1[2]),
    )
}

/// Moves the targets of `model` (see the scenario's `[estimator.controller_model]`): the
/// base body and frames to `base`, the hand body and frames to `d1` (rotations kept).
fn move_model(
    model: &mut Model,
    targets: &GeometryTargets,
    base: Pose,
    d1: Vector3<f64>,
) -> Result<(), DynamicsError> {
    let hand = Pose::new(model.bodies()[targets.hand_body].placement.rotation, d1);
    model.set_body_placement(targets.base_body, base)?;
    model.set_body_placement(targets.hand_body, hand)?;
    for &f in &targets.base_frames {
        model.set_frame_placement(f, base)?;
    }
    for &f in &targets.hand_frames {
        let p = Pose::new(model.frames()[f].placement.rotation, d1);
        model.set_frame_placement(f, p)?;
    }
    Ok(())
}

/// [`move_model`] on the model of a plant view.
fn move_plant(
    plant: &mut TreePlant,
    targets: &GeometryTargets,
    base: Pose,
    d1: Vector3<f64>,
) -> Result<(), ControlError> {
    let hand = Pose::new(
        plant.model().bodies()[targets.hand_body].placement.rotation,
        d1,
    );
    plant.set_body_placement(targets.base_body, base)?;
    plant.set_body_placement(targets.hand_body, hand)?;
    for &f in &targets.base_frames {
        plant.set_frame_placement(f, base)?;
    }
    for &f in &targets.hand_frames {
        let r = plant.model().frames()[f].placement.rotation;
        plant.set_frame_placement(f, Pose::new(r, d1))?;
    }
    Ok(())
}

fn closure_control(
    description: &RunDescription,
    model: &Model,
    estimator: Option<&EstimatorDescription>,
    coupling: Option<&CouplingGain>,
) -> Result<Option<ClosureControl>, ControlError> {
    let c = &description.controller;
    let (Some(file), Some(_)) = (&c.model_file, &c.closure) else {
        return Ok(None);
    };
    let source = c.source.display().to_string();
    let skip = estimator.and_then(|e| e.coupling_constraint.as_deref());
    // The file's constraints without the replaced coupling row (the reduction is built
    // after the identified row is added).
    let mut kept = file.clone();
    kept.reduction = None;
    if let Some(name) = skip {
        kept.joint_constraints.retain(|j| j.name != name);
    }
    let (mut set, _) = build_constraints(&kept, model, &source)?;
    if let (Some(e), Some(gain), Some(_)) = (estimator, coupling, skip) {
        let [rud, fe, sp] = e.coordinates;
        set.push(JointConstraint::new(
            model,
            "identified_wrist_coupling",
            IdentifiedSpCoupling::new(rud, sp, fe, gain.clone()),
        )?)?;
    }
    let reduction = Reduction::new(model, set, &c.controlled)?;
    let rd = ReducedData::new(model, &reduction);
    let n = model.nq();
    Ok(Some(ClosureControl {
        model: model.clone(),
        rd,
        reduction,
        motor_jacobian: description.plant.motor_jacobian.clone(),
        qdot_full: vec![0.0; n],
    }))
}

impl ControlStage {
    /// The stage of feedback variant `variant` of `description`; with an estimator,
    /// `start` is its estimate at the start of the run (the controller's model takes its
    /// geometry and coupling gain).
    pub fn new(
        description: &RunDescription,
        variant: usize,
        start: Option<&WristEstimate>,
    ) -> Result<Self, ControlError> {
        let c = &description.controller;
        let estimator = description.estimator.as_ref();
        let mut model = c.model.clone();
        let coupling = estimator.map(|_| CouplingGain::new(start.map_or(0.5, |s| s.coupling_gain)));
        if let (Some(e), Some(s)) = (estimator, start) {
            let (base, d1) = placements(&e.targets, &s.geometry);
            move_model(&mut model, &e.targets, base, d1)?;
        }
        let mut closure = closure_control(description, &model, estimator, coupling.as_ref())?;
        let n = model.nq();
        let nu = description.plant.nu();
        let mode = match c.coriolis {
            CoriolisForm::Exact(f) => CoriolisMode::Exact(f),
            CoriolisForm::Reference { fd_step } => CoriolisMode::Reference { fd_step },
        };
        let q0 = &description.plant.initial_state[..n];
        let (plant, jw) = match &mut closure {
            None => {
                let tree = AnyPlant::tree_view(
                    model,
                    c.blocks.clone(),
                    mode,
                    description.plant.motor_jacobian.clone(),
                )?;
                let jw = match &c.jw {
                    JwRule::Matrix(m) => m.clone(),
                    JwRule::InputJacobianTimes(s) => &description.plant.motor_jacobian * *s,
                };
                (tree, jw)
            }
            Some(cl) => {
                if let CoriolisMode::Reference { .. } = mode {
                    return Err(ControlError::Block {
                        block: "controller.factorisation".into(),
                        message: "the authors' form (\"reference\") is implemented for open trees only; a closed chain needs an exact factorisation (\"christoffel\" or \"body_jacobian\")".into(),
                    });
                }
                let full = TreePlant::new(model, c.blocks.clone(), mode, DMatrix::identity(n, n))?;
                let reduced = ReducedPlant::new(full, c.controlled.clone(), nu)?
                    .with_damping_velocity(c.damping_velocity);
                let jw = match &c.jw {
                    JwRule::Matrix(m) => m.clone(),
                    JwRule::InputJacobianTimes(s) => {
                        let t = tangent_basis(&cl.model, &cl.reduction, &mut cl.rd, q0)?;
                        let ju = &cl.motor_jacobian * t;
                        ju * *s
                    }
                };
                (AnyPlant::Reduced(reduced), jw)
            }
        };
        let m = c.controlled.len();
        if jw.ncols() != m || jw.nrows() != nu {
            return Err(ControlError::Dimension {
                what: "J_w (controller.jw)",
                expected: format!("{nu}x{m} (motors x controlled coordinates)"),
                got: format!("{}x{}", jw.nrows(), jw.ncols()),
            });
        }
        let gains = Gains {
            jw,
            ..c.gains.clone()
        };
        let chosen = &c.variants[variant.min(c.variants.len() - 1)];
        let mut controller = Controller::new(
            plant,
            gains,
            chosen.feedback.clone(),
            &c.p_hat0,
            c.adapt.clone(),
        )?;
        if chosen.adaptation != AdaptationConfig::default() {
            let tree = controller.plant().tree();
            let (model, blocks) = (tree.model().clone(), tree.blocks().to_vec());
            controller = controller.with_adaptation(&model, &blocks, chosen.adaptation.clone())?;
        }
        let supervisor = match &c.supervisor {
            Some(config) => Some(Supervisor::new(config.clone(), m)?),
            None => None,
        };
        let identified = match (estimator, coupling) {
            (Some(e), Some(coupling)) => Some(Identified {
                targets: e.targets.clone(),
                coordinates: e.coordinates,
                tolerance: e.geometry_tolerance,
                geometry: start.map(|s| s.geometry),
                coupling,
                updates: 0,
            }),
            _ => None,
        };
        Ok(Self {
            controller,
            supervisor,
            torque: vec![0.0; nu],
            closure,
            identified,
            controlled: c.controlled.clone(),
            period: description.timing.control_period(),
            q_full: vec![0.0; n],
            q_c: vec![0.0; m],
            qdot_c: vec![0.0; m],
        })
    }

    /// Moves the controller's model to `geometry` if it changed by more than the tolerance
    /// since the last move; returns whether it moved. Allocation-free.
    pub fn follow_geometry(&mut self, geometry: &WristGeometry) -> Result<bool, ControlError> {
        let Some(id) = &mut self.identified else {
            return Ok(false);
        };
        if let Some(g) = &id.geometry {
            let moved = (g.d0 - geometry.d0).amax() > id.tolerance
                || (g.d1 - geometry.d1).amax() > id.tolerance
                || angle_between(&g.mu0, &geometry.mu0) > id.tolerance;
            if !moved {
                return Ok(false);
            }
        }
        let (base, d1) = placements(&id.targets, geometry);
        if let Some(cl) = &mut self.closure {
            move_model(&mut cl.model, &id.targets, base, d1)?;
        }
        move_plant(
            self.controller.plant_mut().tree_mut(),
            &id.targets,
            base,
            d1,
        )?;
        self.controller.refresh_set_geometry()?;
        id.geometry = Some(*geometry);
        id.updates += 1;
        Ok(true)
    }

    /// One control instant: the measurement `sensed` (model order), the estimate (if the
    /// scenario has an estimator) and the reference of the controlled coordinates. The
    /// torque to hold on the motors is then [`ControlStage::torque`]. Without a supervisor
    /// an error of the controller ends the run; with one it ends in the safe state (and so
    /// does a failure of the closed-chain kinematics before it). Allocation-free.
    pub fn step(
        &mut self,
        sensed: &Sensed,
        estimate: Option<&WristEstimate>,
        reference: &Reference,
    ) -> Result<(), ControlError> {
        let prepared = self.prepare(sensed.q, sensed.qdot, estimate);
        let Some(supervisor) = &mut self.supervisor else {
            prepared?;
            let out = self.controller.step(
                sensed.t,
                &self.q_c,
                &self.qdot_c,
                reference.r,
                reference.rdot,
                reference.rddot,
                self.period,
            )?;
            self.torque.copy_from_slice(out.u.as_slice());
            return Ok(());
        };
        let measurement = Measurement {
            t: sensed.t,
            measured_at: sensed.measured_at,
            q: &self.q_c,
            qdot: &self.qdot_c,
            constraint_residual: sensed.constraint_residual,
        };
        if prepared.is_ok() {
            supervised_step(
                &mut self.controller,
                supervisor,
                &measurement,
                reference,
                self.period,
                &mut self.torque,
            )?;
        } else {
            // The controller cannot run: the supervisor applies its safe state.
            supervisor.admit(&measurement)?;
            supervisor.actuate(None, self.period, &mut self.torque)?;
        }
        Ok(())
    }

    /// The controller's coordinates from the measurement and the estimate, the identified
    /// geometry, and the closed chain's `T`, `Tdot` on the controller's model.
    fn prepare(
        &mut self,
        q: &[f64],
        qdot: &[f64],
        estimate: Option<&WristEstimate>,
    ) -> Result<(), ControlError> {
        self.q_full.copy_from_slice(q);
        for (k, &c) in self.controlled.iter().enumerate() {
            self.qdot_c[k] = qdot[c];
        }
        if let (Some(e), Some(id)) = (estimate, &self.identified) {
            let coordinates = id.coordinates;
            for (j, &c) in coordinates.iter().enumerate() {
                self.q_full[c] = e.angles[j];
                if let Some(k) = self.controlled.iter().position(|&x| x == c) {
                    self.qdot_c[k] = e.rates[j];
                }
            }
            id.coupling.set(e.coupling_gain);
            self.follow_geometry(&e.geometry)?;
        }
        for (k, &c) in self.controlled.iter().enumerate() {
            self.q_c[k] = self.q_full[c];
        }
        if let Some(cl) = &mut self.closure {
            let n = cl.model.nq();
            let m = self.controlled.len();
            tangent_basis(&cl.model, &cl.reduction, &mut cl.rd, &self.q_full)?;
            {
                let t_map = cl.rd.tangent_basis();
                for i in 0..n {
                    let mut s = 0.0;
                    for k in 0..m {
                        s += t_map[(i, k)] * self.qdot_c[k];
                    }
                    cl.qdot_full[i] = s;
                }
            }
            // Tdot with the factors of J_rho of the T just evaluated.
            tangent_basis_rate(
                &cl.model,
                &cl.reduction,
                &mut cl.rd,
                &self.q_full,
                &cl.qdot_full,
            )?;
            let AnyPlant::Reduced(plant) = self.controller.plant_mut() else {
                return Err(ControlError::Block {
                    block: "control stage".into(),
                    message: "a closed chain needs the reduced plant view".into(),
                });
            };
            plant.set_state(
                &self.q_full,
                cl.rd.tangent_basis(),
                cl.rd.tangent_basis_derivative(),
                &cl.motor_jacobian,
            )?;
            if plant.damping_velocity() == DampingVelocity::External {
                plant.set_damping_velocity(qdot)?;
            }
        }
        Ok(())
    }

    /// The torque to hold on the motors after the last [`ControlStage::step`] (the
    /// controller's `u`, or what the supervisor let through).
    pub fn torque(&self) -> &[f64] {
        &self.torque
    }
    /// The supervisor, if the scenario has one.
    pub fn supervisor(&self) -> Option<&Supervisor> {
        self.supervisor.as_ref()
    }
    /// The supervisor's status after the last step, if the scenario has one.
    pub fn supervisor_status(&self) -> Option<&SupervisorStatus> {
        self.supervisor.as_ref().map(Supervisor::status)
    }

    /// The controller (estimates, gains, last outputs).
    pub fn controller(&self) -> &Controller<AnyPlant> {
        &self.controller
    }
    /// The controlled coordinates the controller used last (its `q_r`).
    pub fn controlled_configuration(&self) -> &[f64] {
        &self.q_c
    }
    /// Their rates.
    pub fn controlled_rates(&self) -> &[f64] {
        &self.qdot_c
    }
    /// The full configuration the controller used last (estimated coordinates included).
    pub fn full_configuration(&self) -> &[f64] {
        &self.q_full
    }
    /// How often the controller's model followed a new identified geometry.
    pub fn geometry_updates(&self) -> usize {
        self.identified.as_ref().map_or(0, |i| i.updates)
    }
    /// Parameter names (block order).
    pub fn parameter_names(&self) -> Vec<String> {
        self.controller.plant().parameter_names()
    }
}
