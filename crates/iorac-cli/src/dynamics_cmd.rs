//! `iorac dynamics`: evaluates the terms of paper Eq. (1), `M(q)`, `C(q, qdot)`, `g(q)`,
//! the Slotine-Li torque `tau = M a + C v + g` and the regressor `Y(q, qdot, v, a)` of
//! Eq. (16) (`Y pi = tau`) of a URDF model at the states of a STATES.json file, as JSON.

use std::io::Write;
use std::path::PathBuf;

use clap::{Args, ValueEnum};
use iorac_dynamics::urdf::model_from_urdf_file;
use iorac_dynamics::{
    coriolis_matrix, generalized_gravity, inertia_matrix, inverse_dynamics, regressor, Data,
    Factorisation, Model,
};
use nalgebra::DMatrix;
use serde::Serialize;

use crate::error::CliError;
use crate::states::{read_states, State};

/// The `--help` text of `iorac dynamics`.
pub const LONG_ABOUT: &str = "\
Evaluate the rigid-body dynamics of a URDF model at given joint states and print them as JSON.

INPUTS
  --urdf FILE      URDF robot with revolute, continuous and fixed joints. The root link (the
                   one link that is no joint's child) is the fixed world; every other link is
                   a body and needs an <inertial>. Joint <dynamics damping> is read as viscous
                   damping. Gravity is (0, 0, -9.81) m/s^2 in the root frame.
  --states FILE    JSON, either {\"states\": [STATE, ...]} or a bare [STATE, ...], with
                   STATE = {\"q\": [..], \"qdot\": [..], \"v\": [..], \"a\": [..]}; q and qdot are
                   required, v defaults to qdot and a to zeros; one entry per moving joint in
                   the order of \"joint_names\" (depth first from the root, file order among
                   siblings). Other keys are errors. '-' reads standard input.

OUTPUT (stdout, pretty-printed JSON)
  joint_names      moving joints, the order of q and of every row below
  parameter_names  regressor columns, ten per body: <link>.m, .mx, .my, .mz (m times the
                   centre of mass), .Ixx, .Ixy, .Iyy, .Ixz, .Iyz, .Izz (inertia about the link
                   frame origin, link axes)
  parameters       the model's values of those parameters (pi)
  damping          viscous damping per joint (N m s/rad); not included in tau
  factorisation    christoffel or body_jacobian
  states           per input state: q, qdot, v, a (as used), M (inertia matrix, list of rows),
                   C (Coriolis matrix, list of rows), C_qdot (C qdot), gravity (g(q)),
                   tau (M a + C v + g), regressor (Y, one row per joint, Y pi = tau)

CONVENTIONS
  Generalized forces on the left-hand side: M(q) qddot + C(q, qdot) qdot + g(q) = tau (plus
  damping D qdot, reported separately). SI units, angles in rad. C is the
  Christoffel-consistent factorisation unless --factorisation body_jacobian; both make
  Mdot - 2C skew-symmetric and give the same C qdot, but C, and tau and Y when v != qdot,
  depend on the choice.

Errors are printed as one line 'error: ...' on stderr, with exit code 1.";

/// Arguments of `iorac dynamics`.
#[derive(Debug, Args)]
pub struct DynamicsArgs {
    /// URDF file of the robot (revolute, continuous and fixed joints).
    #[arg(long, value_name = "FILE")]
    pub urdf: PathBuf,
    /// States to evaluate: {"states": [...]} or a bare array; '-' reads standard input.
    #[arg(long, value_name = "STATES.json")]
    pub states: PathBuf,
    /// Coriolis factorisation of C (and of tau and the regressor when v != qdot).
    #[arg(long, value_enum, default_value_t = FactorisationArg::Christoffel)]
    pub factorisation: FactorisationArg,
}

/// The `--factorisation` choices.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FactorisationArg {
    /// Christoffel-consistent C (C_ij = Gamma_ijk qdot_k).
    #[value(name = "christoffel")]
    Christoffel,
    /// Body-Jacobian factorisation about each body frame origin.
    #[value(name = "body_jacobian", alias = "body-jacobian")]
    BodyJacobian,
}

impl FactorisationArg {
    fn factorisation(self) -> Factorisation {
        match self {
            FactorisationArg::Christoffel => Factorisation::Christoffel,
            FactorisationArg::BodyJacobian => Factorisation::BodyJacobian,
        }
    }

    fn name(self) -> &'static str {
        match self {
            FactorisationArg::Christoffel => "christoffel",
            FactorisationArg::BodyJacobian => "body_jacobian",
        }
    }
}

/// The JSON document printed by `iorac dynamics`.
#[derive(Debug, Serialize)]
struct Report {
    joint_names: Vec<String>,
    parameter_names: Vec<String>,
    parameters: Vec<f64>,
    damping: Vec<f64>,
    factorisation: &'static str,
    states: Vec<StateReport>,
}

/// The dynamics at one state.
#[derive(Debug, Serialize)]
struct StateReport {
    q: Vec<f64>,
    qdot: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
    #[serde(rename = "M")]
    inertia_matrix: Vec<Vec<f64>>,
    #[serde(rename = "C")]
    coriolis_matrix: Vec<Vec<f64>>,
    #[serde(rename = "C_qdot")]
    coriolis_times_qdot: Vec<f64>,
    gravity: Vec<f64>,
    tau: Vec<f64>,
    regressor: Vec<Vec<f64>>,
}

/// Runs `iorac dynamics`, writing the JSON report to `out`.
pub fn run(args: &DynamicsArgs, out: &mut impl Write) -> Result<(), CliError> {
    let model = model_from_urdf_file(&args.urdf)?;
    let inputs = read_states(&args.states)?;
    let source = if args.states == std::path::Path::new("-") {
        "<stdin>".to_string()
    } else {
        args.states.display().to_string()
    };
    let joint_names = model.coordinate_names();
    let states = inputs
        .into_iter()
        .enumerate()
        .map(|(i, s)| s.resolve(&joint_names, &format!("{source}: state {i}")))
        .collect::<Result<Vec<State>, CliError>>()?;
    let factorisation = args.factorisation.factorisation();
    let mut data = Data::new(&model);
    let reports = states
        .into_iter()
        .enumerate()
        .map(|(i, state)| {
            evaluate(&model, &mut data, state, factorisation)
                .map_err(|e| CliError::input(format!("{source}: state {i}"), e.to_string()))
        })
        .collect::<Result<Vec<StateReport>, CliError>>()?;
    let report = Report {
        joint_names,
        parameter_names: model.parameter_names(),
        parameters: model.parameters(),
        damping: model.damping().to_vec(),
        factorisation: args.factorisation.name(),
        states: reports,
    };
    serde_json::to_writer_pretty(&mut *out, &report).map_err(|e| CliError::Output(e.into()))?;
    writeln!(out).map_err(CliError::Output)?;
    out.flush().map_err(CliError::Output)
}

/// All dynamics terms at one state.
fn evaluate(
    model: &Model,
    data: &mut Data,
    state: State,
    factorisation: Factorisation,
) -> iorac_dynamics::Result<StateReport> {
    let State { q, qdot, v, a } = state;
    let inertia = rows(inertia_matrix(model, data, &q)?);
    let coriolis = coriolis_matrix(model, data, &q, &qdot, factorisation)?.clone();
    let coriolis_times_qdot = (0..coriolis.nrows())
        .map(|i| {
            (0..coriolis.ncols())
                .map(|j| coriolis[(i, j)] * qdot[j])
                .sum()
        })
        .collect();
    let gravity = generalized_gravity(model, data, &q)?
        .iter()
        .copied()
        .collect();
    let tau = inverse_dynamics(model, data, &q, &qdot, &v, &a, factorisation)?
        .iter()
        .copied()
        .collect();
    let regressor = rows(regressor(model, data, &q, &qdot, &v, &a, factorisation)?);
    Ok(StateReport {
        q,
        qdot,
        v,
        a,
        inertia_matrix: inertia,
        coriolis_matrix: rows(&coriolis),
        coriolis_times_qdot,
        gravity,
        tau,
        regressor,
    })
}

/// A matrix as a list of rows.
fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect()
}
