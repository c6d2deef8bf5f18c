//! `iorac dynamics`: evaluates the terms of paper Eq. (1), `M(q)`, `C(q, qdot)`, `g(q)`,
//! the Slotine-Li torque `tau = M a + C v + g` and the regressor `Y(q, qdot, v, a)` of
//! Eq. (16) (`Y pi = tau`) of a URDF model at the states of a STATES.json file, as JSON.

use std::io::Write;
use std::path::PathBuf;

use clap::{Args, ValueEnum};
use iorac_dynamics::{
    coriolis_matrix, generalized_gravity, inertia_matrix, inverse_dynamics, link_regressor,
    load_urdf_file, regressor, Data, Factorisation, JointKind, Model, UrdfOptions,
};
use nalgebra::DMatrix;
use serde::Serialize;

use iorac_control::{controller_from_entries, CoriolisMode, PlantModel, TreePlant};
use iorac_dynamics::reduction::{reduced_dynamics, ReducedData, Reduction};

use crate::error::CliError;
use crate::states::{read_states, State};

/// The `--help` text of `iorac dynamics`.
pub const LONG_ABOUT: &str = "\
Evaluate the rigid-body dynamics of a URDF model at given joint states and print them as JSON.

INPUTS
  --urdf FILE      URDF robot with revolute, continuous, prismatic and fixed joints. The root
                   link (the one link that is no joint's child) is the fixed world. A link
                   without <inertial> (or with an all-zero one) is a massless frame; point
                   masses are bodies; other non-physical inertias are errors unless
                   --allow-nonphysical-inertia (then a warning on stderr names the link).
                   Links on fixed joints are merged into the body they are fixed to (a frame
                   of it, its inertia added) unless --no-merge or --keep-link NAME. Joint
                   <dynamics damping> is read as viscous damping, <limit> as joint limits.
                   Gravity is (0, 0, -9.81) m/s^2 in the root frame.
  --model FILE     instead of --urdf: a TOML model description (see models/), which may
                   declare [[uncertain]] parameter groups (paper Eq. 3); then states that
                   carry \"zeta\" and \"zeta_dot\" also get the parameter Jacobian J_p.
  --states FILE    JSON, either {\"states\": [STATE, ...]} or a bare [STATE, ...], with
                   STATE = {\"q\": [..], \"qdot\": [..], \"v\": [..], \"a\": [..]}; q and qdot are
                   required, v defaults to qdot and a to zeros; one entry per moving joint in
                   the order of \"joint_names\" (depth first from the root, file order among
                   siblings). Optional \"zeta\", \"zeta_dot\" (Eq. 15a) for J_p with --model.
                   Other keys are errors. '-' reads standard input.

OUTPUT (stdout, pretty-printed JSON)
  joint_names      moving joints, the order of q and of every row below
  joints           per moving joint: name, type (revolute | prismatic), axis (joint frame),
                   limits {lower, upper, velocity, effort} (null = no limit)
  merged_links     links on fixed joints merged into bodies: link, joint, body (null: the
                   world)
  parameter_names  regressor columns, ten per body: <link>.m, .mx, .my, .mz (m times the
                   centre of mass), .Ixx, .Ixy, .Iyy, .Ixz, .Iyz, .Izz (inertia about the link
                   frame origin, link axes)
  parameters       the model's values of those parameters (pi)
  damping          viscous damping per joint (N m s/rad); not included in tau
  factorisation    christoffel or body_jacobian
  link_parameter_names, link_parameters
                   when links were merged: ten per body (its own link's part), then ten per
                   merged link, with link_regressor per state (link_regressor times
                   link_parameters = tau)
  states           per input state: q, qdot, v, a (as used), M (inertia matrix, list of rows),
                   C (Coriolis matrix, list of rows), C_qdot (C qdot), gravity (g(q)),
                   tau (M a + C v + g), regressor (Y, one row per joint, Y pi = tau);
                   with uncertain parameters and zeta: J_p (one row per uncertain
                   parameter, one column per joint; J_p^T p + u_f = M zeta_dot + C zeta + h,
                   Eq. 16) and u_f (the known part M0 zeta_dot + C0 zeta + h0 of the
                   controller's model: the description with each uncertain body's inertia
                   set to its entry's nominal, \"zero\", \"model\" (default) or numbers)
  uncertain_parameter_names  rows of J_p, when the model declares uncertain parameters
  closed chains    for a model with [[closures]] / [[joint_constraints]] and [reduction]:
                   independent_joints, and per state constraint_residual r(q),
                   constraint_jacobian J(q) (rows per constraint, columns per joint),
                   T (qdot = T qdot_r, Eq. 23), Tdot, M_r = T^T M T, C_r_qdot_r
                   (C_r = T^T C T + T^T M Tdot), h_r = T^T (g + D qdot), and
                   reduced_joint_torque_map = T^T (column j: the reduced generalized force of
                   a unit torque at joint j; the reduced input Jacobian of motors at joints
                   is its actuated columns). States should be consistent (r = 0, J qdot = 0).

CONVENTIONS
  Generalized forces on the left-hand side: M(q) qddot + C(q, qdot) qdot + g(q) = tau (plus
  damping D qdot, reported separately). SI units: rad and N m for revolute joints, m and N
  for prismatic ones. C is the Christoffel-consistent factorisation unless --factorisation
  body_jacobian; both make Mdot - 2C skew-symmetric and give the same C qdot, but C, and tau
  and Y when v != qdot, depend on the choice (the body-Jacobian C also on the body frames,
  so on merging).

Errors are printed as one line 'error: ...' on stderr, with exit code 1.";

/// Arguments of `iorac dynamics`.
#[derive(Debug, Args)]
#[command(group(clap::ArgGroup::new("source").required(true).args(["urdf", "model"])))]
pub struct DynamicsArgs {
    /// URDF file of the robot (revolute, continuous, prismatic and fixed joints).
    #[arg(long, value_name = "FILE")]
    pub urdf: Option<PathBuf>,
    /// Keep every link on a fixed joint a body (do not merge fixed links).
    #[arg(long, requires = "urdf")]
    pub no_merge: bool,
    /// Keep this link on a fixed joint a body (repeatable).
    #[arg(long, value_name = "LINK", requires = "urdf")]
    pub keep_link: Vec<String>,
    /// Load non-physical URDF inertias anyway (a warning on stderr names each link).
    #[arg(long, requires = "urdf")]
    pub allow_nonphysical_inertia: bool,
    /// TOML model description (models/*.toml); may declare `[[uncertain]]` parameters.
    #[arg(long, value_name = "MODEL.toml")]
    pub model: Option<PathBuf>,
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

/// One moving joint of the report.
#[derive(Debug, Serialize)]
struct JointReport {
    name: String,
    #[serde(rename = "type")]
    kind: &'static str,
    axis: [f64; 3],
    limits: LimitsReport,
}

/// Joint limits; `None` (null) for no limit.
#[derive(Debug, Serialize)]
struct LimitsReport {
    lower: Option<f64>,
    upper: Option<f64>,
    velocity: Option<f64>,
    effort: Option<f64>,
}

/// A link merged into a body.
#[derive(Debug, Serialize)]
struct MergedLinkReport {
    link: String,
    joint: String,
    body: Option<String>,
}

/// The JSON document printed by `iorac dynamics`.
#[derive(Debug, Serialize)]
struct Report {
    joint_names: Vec<String>,
    joints: Vec<JointReport>,
    merged_links: Vec<MergedLinkReport>,
    parameter_names: Vec<String>,
    parameters: Vec<f64>,
    damping: Vec<f64>,
    factorisation: &'static str,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    link_parameter_names: Vec<String>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    link_parameters: Vec<f64>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    uncertain_parameter_names: Vec<String>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    independent_joints: Vec<String>,
    states: Vec<StateReport>,
}

/// The closed-chain terms at one state (paper Eq. 23).
#[derive(Debug, Serialize)]
struct ReducedReport {
    constraint_residual: Vec<f64>,
    constraint_jacobian: Vec<Vec<f64>>,
    #[serde(rename = "T")]
    tangent_basis: Vec<Vec<f64>>,
    #[serde(rename = "Tdot")]
    tangent_basis_derivative: Vec<Vec<f64>>,
    #[serde(rename = "M_r")]
    reduced_inertia: Vec<Vec<f64>>,
    #[serde(rename = "C_r_qdot_r")]
    reduced_coriolis_qdot: Vec<f64>,
    h_r: Vec<f64>,
    reduced_joint_torque_map: Vec<Vec<f64>>,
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
    #[serde(skip_serializing_if = "Option::is_none")]
    link_regressor: Option<Vec<Vec<f64>>>,
    #[serde(rename = "J_p", skip_serializing_if = "Option::is_none")]
    parameter_jacobian: Option<Vec<Vec<f64>>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    u_f: Option<Vec<f64>>,
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    reduced: Option<ReducedReport>,
}

/// Runs `iorac dynamics`, writing the JSON report to `out`.
pub fn run(args: &DynamicsArgs, out: &mut impl Write) -> Result<(), CliError> {
    let (model, entries) = match (&args.urdf, &args.model) {
        (Some(urdf), _) => {
            let options = UrdfOptions {
                merge_fixed_links: !args.no_merge,
                keep_links: args.keep_link.clone(),
                allow_nonphysical_inertia: args.allow_nonphysical_inertia,
            };
            let imported = load_urdf_file(urdf, &options)?;
            for w in &imported.warnings {
                eprintln!("warning: {w}");
            }
            (imported.model, Vec::new())
        }
        (None, Some(path)) => load_model_with_uncertain(path)?,
        (None, None) => return Err(CliError::input("iorac dynamics", "give --urdf or --model")),
    };
    let mut plant = if entries.is_empty() {
        None
    } else {
        let (controller, blocks) =
            controller_from_entries(&model, &entries, true, &model_source(args))
                .map_err(|e| CliError::input(model_source(args), e.to_string()))?;
        let nq = model.nq();
        Some(
            TreePlant::new(
                controller,
                blocks,
                CoriolisMode::Exact(args.factorisation.factorisation()),
                DMatrix::identity(nq, nq),
            )
            .map_err(|e| CliError::input(model_source(args), e.to_string()))?,
        )
    };
    let mut closed = match &args.model {
        Some(path) => closed_chain(path)?,
        None => None,
    };
    let inputs = read_states(&args.states)?;
    let source = if args.states == std::path::Path::new("-") {
        "<stdin>".to_string()
    } else {
        args.states.display().to_string()
    };
    check_result_size(inputs.len(), &model, &source)?;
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
            evaluate(
                &model,
                &mut data,
                state,
                factorisation,
                plant.as_mut(),
                closed.as_mut(),
            )
            .and_then(|report| match first_non_finite(&report) {
                None => Ok(report),
                Some(bad) => Err(format!(
                    "{bad}: the state's values are too large for f64 arithmetic (largest |q| \
                     = {}, |qdot| = {}, |v| = {}, |a| = {}); give smaller values",
                    largest(&report.q),
                    largest(&report.qdot),
                    largest(&report.v),
                    largest(&report.a)
                )),
            })
            .map_err(|e| CliError::input(format!("{source}: state {i}"), e))
        })
        .collect::<Result<Vec<StateReport>, CliError>>()?;
    let merged = !model.merged_links().is_empty();
    let report = Report {
        joints: joint_reports(&model),
        merged_links: model
            .merged_links()
            .iter()
            .map(|l| MergedLinkReport {
                link: l.name.clone(),
                joint: l.joint_name.clone(),
                body: l.body.map(|b| model.bodies()[b].name.clone()),
            })
            .collect(),
        link_parameter_names: if merged {
            model.link_parameter_names()
        } else {
            Vec::new()
        },
        link_parameters: if merged {
            model.link_parameters()
        } else {
            Vec::new()
        },
        joint_names,
        parameter_names: model.parameter_names(),
        parameters: model.parameters(),
        damping: model.damping().to_vec(),
        factorisation: args.factorisation.name(),
        uncertain_parameter_names: plant
            .as_ref()
            .map(|p| p.parameter_names())
            .unwrap_or_default(),
        independent_joints: closed
            .as_ref()
            .map(|(r, _)| {
                let names = model.coordinate_names();
                r.independent().iter().map(|&c| names[c].clone()).collect()
            })
            .unwrap_or_default(),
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
    plant: Option<&mut TreePlant>,
    closed: Option<&mut (Reduction, ReducedData)>,
) -> Result<StateReport, String> {
    let State {
        q,
        qdot,
        v,
        a,
        zeta,
    } = state;
    let (parameter_jacobian, u_f) = match (plant, &zeta) {
        (Some(plant), Some((z, zd))) => {
            let nq = q.len();
            let np = plant.np();
            let mut jp = DMatrix::zeros(np, nq);
            let mut uf = nalgebra::DVector::zeros(nq);
            plant
                .evaluate(0.0, &q, &qdot, z, zd, &vec![0.0; np], &mut uf, &mut jp)
                .map_err(|e| e.to_string())?;
            (Some(rows(&jp)), Some(uf.iter().copied().collect()))
        }
        _ => (None, None),
    };
    let terms =
        dynamics_terms(model, data, &q, &qdot, &v, &a, factorisation).map_err(|e| e.to_string())?;
    let reduced = match closed {
        Some((reduction, rd)) => Some(
            reduced_terms(model, reduction, rd, &q, &qdot, factorisation)
                .map_err(|e| e.to_string())?,
        ),
        None => None,
    };
    Ok(StateReport {
        q,
        qdot,
        v,
        a,
        inertia_matrix: terms.0,
        coriolis_matrix: terms.1,
        coriolis_times_qdot: terms.2,
        gravity: terms.3,
        tau: terms.4,
        regressor: terms.5,
        link_regressor: terms.6,
        parameter_jacobian,
        u_f,
        reduced,
    })
}

/// Most result values of one `iorac dynamics` call (all states together): 2e7 numbers,
/// 160 MB in memory and about 400 MB of JSON.
pub const MAX_RESULT_VALUES: usize = 20_000_000;

/// Checks that `states` states of `model` stay within [`MAX_RESULT_VALUES`] (an upper bound
/// per state: M and C, three vectors, the body and link regressors; checked arithmetic).
fn check_result_size(states: usize, model: &Model, source: &str) -> Result<(), CliError> {
    let n = model.nq();
    let links = model.bodies().len() + model.merged_links().len();
    let per_state = links
        .checked_mul(20)
        .and_then(|columns| columns.checked_add(2 * n + 3))
        .and_then(|columns| columns.checked_mul(n));
    match per_state.and_then(|v| v.checked_mul(states)) {
        Some(total) if total <= MAX_RESULT_VALUES => Ok(()),
        _ => Err(CliError::input(
            source,
            format!(
                "{states} states of a robot with {n} joints give too many results (at most \
                 {MAX_RESULT_VALUES} numbers per call, about {} states of this robot); split \
                 the states into several files",
                MAX_RESULT_VALUES / per_state.unwrap_or(usize::MAX).max(1)
            ),
        )),
    }
}

/// One result of a state: a vector or a matrix (list of rows).
enum Values<'a> {
    Vector(&'a [f64]),
    Matrix(&'a [Vec<f64>]),
}

/// The first entry of a state's results that is not finite, as `name[i]` or `name[i][j]`
/// (the output's key) with its value, in the order of the output; `None` if all are finite.
fn first_non_finite(r: &StateReport) -> Option<String> {
    use Values::{Matrix, Vector};
    let mut results = vec![
        ("M", Matrix(&r.inertia_matrix)),
        ("C", Matrix(&r.coriolis_matrix)),
        ("C_qdot", Vector(&r.coriolis_times_qdot)),
        ("gravity", Vector(&r.gravity)),
        ("tau", Vector(&r.tau)),
        ("regressor", Matrix(&r.regressor)),
    ];
    if let Some(y) = &r.link_regressor {
        results.push(("link_regressor", Matrix(y)));
    }
    if let Some(jp) = &r.parameter_jacobian {
        results.push(("J_p", Matrix(jp)));
    }
    if let Some(uf) = &r.u_f {
        results.push(("u_f", Vector(uf)));
    }
    if let Some(x) = &r.reduced {
        results.extend([
            ("constraint_residual", Vector(&x.constraint_residual)),
            ("constraint_jacobian", Matrix(&x.constraint_jacobian)),
            ("T", Matrix(&x.tangent_basis)),
            ("Tdot", Matrix(&x.tangent_basis_derivative)),
            ("M_r", Matrix(&x.reduced_inertia)),
            ("C_r_qdot_r", Vector(&x.reduced_coriolis_qdot)),
            ("h_r", Vector(&x.h_r)),
        ]);
    }
    let bad = |v: &[f64]| v.iter().position(|x| !x.is_finite());
    results.iter().find_map(|(name, values)| match values {
        Vector(v) => bad(v).map(|i| format!("{name}[{i}] is not finite ({})", v[i])),
        Matrix(m) => m.iter().enumerate().find_map(|(i, row)| {
            bad(row).map(|j| format!("{name}[{i}][{j}] is not finite ({})", row[j]))
        }),
    })
}

/// The largest magnitude of a vector, as messages show it.
fn largest(v: &[f64]) -> String {
    iorac_dynamics::input::number(v.iter().fold(0.0, |m: f64, x| m.max(x.abs())))
}

/// Residual, Jacobian, T, Tdot, M_r, C_r qdot_r, h_r and T^T at one state.
fn reduced_terms(
    model: &Model,
    reduction: &Reduction,
    rd: &mut ReducedData,
    q: &[f64],
    qdot: &[f64],
    factorisation: Factorisation,
) -> iorac_dynamics::Result<ReducedReport> {
    let (data, cdata) = rd.parts_mut();
    let residual: Vec<f64> = reduction
        .constraints()
        .residual(model, data, cdata, q)?
        .iter()
        .copied()
        .collect();
    reduced_dynamics(model, reduction, rd, q, qdot, factorisation)?;
    let t = rd.tangent_basis();
    Ok(ReducedReport {
        constraint_residual: residual,
        constraint_jacobian: rows(rd.constraint_data().jacobian()),
        tangent_basis: rows(t),
        tangent_basis_derivative: rows(rd.tangent_basis_derivative()),
        reduced_inertia: rows(rd.mass()),
        reduced_coriolis_qdot: rd.coriolis_qdot().iter().copied().collect(),
        h_r: rd.h().iter().copied().collect(),
        reduced_joint_torque_map: rows(&t.transpose()),
    })
}

/// The reduction of a model file with closures, if it declares any.
fn closed_chain(path: &std::path::Path) -> Result<Option<(Reduction, ReducedData)>, CliError> {
    let constrained = iorac_dynamics::model_file::load_constrained_model_file(path)?;
    if constrained.constraints.rows() == 0 {
        return Ok(None);
    }
    let reduction = constrained.reduction()?;
    let rd = ReducedData::new(&constrained.model, &reduction);
    Ok(Some((reduction, rd)))
}

/// M, C, C qdot, g, tau, Y and (with merged links) the per-link Y at one state.
type Terms = (
    Vec<Vec<f64>>,
    Vec<Vec<f64>>,
    Vec<f64>,
    Vec<f64>,
    Vec<f64>,
    Vec<Vec<f64>>,
    Option<Vec<Vec<f64>>>,
);

/// Kind, axis and limits of every moving joint.
fn joint_reports(model: &Model) -> Vec<JointReport> {
    let finite = |x: f64| x.is_finite().then_some(x);
    model
        .coordinate_names()
        .into_iter()
        .enumerate()
        .map(|(c, name)| {
            let kind = model.coordinate_kind(c).unwrap_or(JointKind::Fixed);
            let axis = kind.axis().unwrap_or_default();
            let l = model.joint_limits()[c];
            JointReport {
                name,
                kind: kind.name(),
                axis: [axis.x, axis.y, axis.z],
                limits: LimitsReport {
                    lower: finite(l.lower),
                    upper: finite(l.upper),
                    velocity: finite(l.velocity),
                    effort: finite(l.effort),
                },
            }
        })
        .collect()
}

fn dynamics_terms(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    qdot: &[f64],
    v: &[f64],
    a: &[f64],
    factorisation: Factorisation,
) -> iorac_dynamics::Result<Terms> {
    let (q, qdot, v, a) = (q, qdot, v, a);
    let inertia = rows(inertia_matrix(model, data, q)?);
    let coriolis = coriolis_matrix(model, data, q, qdot, factorisation)?.clone();
    let coriolis_times_qdot = (0..coriolis.nrows())
        .map(|i| {
            (0..coriolis.ncols())
                .map(|j| coriolis[(i, j)] * qdot[j])
                .sum()
        })
        .collect();
    let gravity = generalized_gravity(model, data, q)?
        .iter()
        .copied()
        .collect();
    let tau = inverse_dynamics(model, data, q, qdot, v, a, factorisation)?
        .iter()
        .copied()
        .collect();
    let regressor = rows(regressor(model, data, q, qdot, v, a, factorisation)?);
    let per_link = if model.merged_links().is_empty() {
        None
    } else {
        let mut y = DMatrix::zeros(model.nq(), model.link_parameter_names().len());
        link_regressor(model, data, &mut y)?;
        Some(rows(&y))
    };
    Ok((
        inertia,
        rows(&coriolis),
        coriolis_times_qdot,
        gravity,
        tau,
        regressor,
        per_link,
    ))
}

/// The model of a TOML description and its `[[uncertain]]` entries.
fn load_model_with_uncertain(
    path: &std::path::Path,
) -> Result<(Model, Vec<iorac_dynamics::model_file::UncertainEntry>), CliError> {
    let (model, warnings) = iorac_dynamics::model_file::load_model_file_with_warnings(path)?;
    for w in &warnings {
        eprintln!("warning: {w}");
    }
    let source = path.display().to_string();
    let text =
        iorac_dynamics::input::read_text_file(path, iorac_dynamics::input::MAX_MODEL_FILE_BYTES)
            .map_err(|e| CliError::input(&source, e))?;
    let file = iorac_dynamics::model_file::parse_model_file(&text, &source)?;
    Ok((model, file.uncertain))
}

fn model_source(args: &DynamicsArgs) -> String {
    args.model
        .as_ref()
        .or(args.urdf.as_ref())
        .map(|p| p.display().to_string())
        .unwrap_or_default()
}

/// A matrix as a list of rows.
fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect()
}
