//! The compile stage of the safety options: per feedback variant the parameter update's
//! options (laws and physical sets per block, leakage, dead zone, anti-windup; see
//! `iorac_control::adaptation`), the safety supervisor's per-motor limits (the controller
//! model's joint limits, e.g. a URDF `<limit>`, overridden by `[supervisor]`) and the
//! injected sensor faults. Every error names the key and what is allowed.

// `ScenarioError` is returned once per scenario load (never in a loop).
#![allow(clippy::result_large_err)]

use iorac_control::supervisor::{JointLimits, Recovery, SafeState, SupervisorConfig, Watchdog};
use iorac_control::{
    AdaptationConfig, AntiWindup, AxisBox, BlockLaw, Ellipsoid, Leakage, MassRegion,
    ParameterBlock, PhysicalSet,
};
use iorac_dynamics::Model;
use nalgebra::DMatrix;

use super::compile::Ctx;
use super::description::SensorFault;
use super::error::ScenarioError;
use super::file::{
    AdaptationSection, AntiWindupSpec, BlockSection, BoxSpec, LawSpec, LeakageSpec, MassRegionSpec,
    PerMotor, PriorName, PriorSpec, RecoverySpec, SafeStateSpec, ScenarioFile, SupervisorSection,
};

/// A variant's adaptation options: each key of `variant` replaces the controller's.
fn merged(
    controller: Option<&AdaptationSection>,
    variant: Option<&AdaptationSection>,
) -> AdaptationSection {
    let base = controller.cloned().unwrap_or_default();
    let Some(v) = variant else {
        return base;
    };
    AdaptationSection {
        law: v.law.or(base.law),
        leakage: v.leakage.or(base.leakage),
        prior: v.prior.clone().or(base.prior),
        dead_zone: v.dead_zone.or(base.dead_zone),
        anti_windup: v.anti_windup.or(base.anti_windup),
    }
}

fn axis_box(ctx: &Ctx, key: &str, b: &BoxSpec) -> Result<AxisBox, ScenarioError> {
    let three = |what: &str, v: &[f64]| -> Result<[f64; 3], ScenarioError> {
        let k = format!("{key}.{what}");
        if v.len() != 3 {
            return Err(ctx.invalid(
                &k,
                format!("has {} entries; give 3 (x, y, z in m)", v.len()),
            ));
        }
        ctx.finite_list(&k, v)?;
        Ok([v[0], v[1], v[2]])
    };
    let (lower, upper) = (three("lower", &b.lower)?, three("upper", &b.upper)?);
    if lower.iter().zip(&upper).any(|(l, u)| l > u) {
        return Err(ctx.invalid(key, "needs lower <= upper on every axis"));
    }
    Ok(AxisBox { lower, upper })
}

/// Entries of a per-parameter bound list (`n` finite numbers).
fn bound_list(ctx: &Ctx, key: &str, v: &[f64], n: usize) -> Result<Vec<f64>, ScenarioError> {
    if v.len() != n {
        return Err(ctx.invalid(
            key,
            format!("has {} entries; the block has {n} parameters", v.len()),
        ));
    }
    ctx.finite_list(key, v)?;
    Ok(v.to_vec())
}

/// The physical set of block `k` (its kind's plain set, narrowed by `[blocks.set]`).
pub(super) fn physical_set(
    ctx: &Ctx,
    k: usize,
    section: &BlockSection,
    block: &ParameterBlock,
) -> Result<PhysicalSet, ScenarioError> {
    let key = format!("blocks[{k}].set");
    let plain = PhysicalSet::physical(block);
    let Some(set) = &section.set else {
        return Ok(plain);
    };
    let not_for = |what: &str| -> ScenarioError {
        ctx.invalid(
            &format!("{key}.{what}"),
            format!("does not apply to a block of kind \"{}\"", section.kind),
        )
    };
    let minimum_mass = match set.minimum_mass {
        Some(m) => ctx.non_negative(&format!("{key}.minimum_mass"), m)?,
        None => 0.0,
    };
    let centre_of_mass = match &set.centre_of_mass {
        Some(b) => Some(axis_box(ctx, &format!("{key}.centre_of_mass"), b)?),
        None => None,
    };
    let body = matches!(
        block,
        ParameterBlock::PaperBody { .. }
            | ParameterBlock::PaperBodyFullInertia { .. }
            | ParameterBlock::RigidBody { .. }
    );
    if !body {
        if set.minimum_mass.is_some() {
            return Err(not_for("minimum_mass"));
        }
        if set.centre_of_mass.is_some() {
            return Err(not_for("centre_of_mass"));
        }
    }
    if set.mass_region.is_some() && !matches!(block, ParameterBlock::RigidBody { .. }) {
        return Err(not_for("mass_region"));
    }
    if set.maximum.is_some() && !matches!(block, ParameterBlock::JointDamping { .. }) {
        return Err(not_for("maximum"));
    }
    if (set.lower.is_some() || set.upper.is_some())
        && !matches!(block, ParameterBlock::Bmflc { .. })
    {
        return Err(not_for(if set.lower.is_some() {
            "lower"
        } else {
            "upper"
        }));
    }
    let n = block.len();
    Ok(match plain {
        PhysicalSet::PaperBody { .. } => PhysicalSet::PaperBody {
            minimum_mass,
            centre_of_mass,
        },
        PhysicalSet::PaperBodyFullInertia { .. } => PhysicalSet::PaperBodyFullInertia {
            minimum_mass,
            centre_of_mass,
        },
        PhysicalSet::RigidBody { .. } => PhysicalSet::RigidBody {
            minimum_mass,
            centre_of_mass,
            mass_region: match &set.mass_region {
                None => None,
                Some(MassRegionSpec::Box(b)) => Some(MassRegion::Box(axis_box(
                    ctx,
                    &format!("{key}.mass_region.box"),
                    b,
                )?)),
                Some(MassRegionSpec::Ellipsoid(e)) => {
                    let k = format!("{key}.mass_region.ellipsoid");
                    let b = axis_box(
                        ctx,
                        &k,
                        &BoxSpec {
                            lower: e.centre.clone(),
                            upper: e.centre.clone(),
                        },
                    )?;
                    if e.semi_axes.len() != 3
                        || e.semi_axes.iter().any(|a| !(a.is_finite() && *a > 0.0))
                    {
                        return Err(ctx.invalid(
                            &format!("{k}.semi_axes"),
                            "needs 3 finite semi-axes > 0 (m)",
                        ));
                    }
                    Some(MassRegion::Ellipsoid(Ellipsoid {
                        centre: b.lower,
                        semi_axes: [e.semi_axes[0], e.semi_axes[1], e.semi_axes[2]],
                    }))
                }
            },
        },
        PhysicalSet::Damping { .. } => PhysicalSet::Damping {
            maximum: match &set.maximum {
                Some(v) => {
                    let v = bound_list(ctx, &format!("{key}.maximum"), v, n)?;
                    if v.iter().any(|d| *d < 0.0) {
                        return Err(ctx.invalid(
                            &format!("{key}.maximum"),
                            "damping bounds must be >= 0 (N m s/rad)",
                        ));
                    }
                    Some(v)
                }
                None => None,
            },
        },
        PhysicalSet::Unconstrained | PhysicalSet::Box { .. } => match (&set.lower, &set.upper) {
            (Some(l), Some(u)) => {
                let lower = bound_list(ctx, &format!("{key}.lower"), l, n)?;
                let upper = bound_list(ctx, &format!("{key}.upper"), u, n)?;
                if lower.iter().zip(&upper).any(|(l, u)| l > u) {
                    return Err(ctx.invalid(&key, "needs lower <= upper for every weight"));
                }
                PhysicalSet::Box { lower, upper }
            }
            (None, None) => PhysicalSet::Unconstrained,
            _ => {
                return Err(ctx.invalid(
                    &key,
                    "a weight box needs both lower and upper (one per weight)",
                ))
            }
        },
    })
}

/// The update options of every feedback variant (`variants[k]` is `file.feedback[k]`, or
/// the single default variant).
pub(super) fn adaptation_configs(
    ctx: &Ctx,
    file: &ScenarioFile,
    blocks: &[ParameterBlock],
    variant_count: usize,
) -> Result<Vec<AdaptationConfig>, ScenarioError> {
    let np: usize = blocks.iter().map(ParameterBlock::len).sum();
    let controller = file.controller.adaptation.as_ref();
    let mut sets = Vec::with_capacity(blocks.len());
    for (k, (section, block)) in file.blocks.iter().zip(blocks).enumerate() {
        sets.push(physical_set(ctx, k, section, block)?);
        if let Some(g) = section.natural_gain {
            ctx.positive(&format!("blocks[{k}].natural_gain"), g)?;
        }
    }
    let mut out = Vec::with_capacity(variant_count);
    for v in 0..variant_count {
        let own = file.feedback.get(v).and_then(|f| f.adaptation.as_ref());
        let (key, options) = match own {
            Some(_) => (format!("feedback[{v}].adaptation"), merged(controller, own)),
            None => (
                "controller.adaptation".to_string(),
                merged(controller, None),
            ),
        };
        let mut laws = Vec::with_capacity(blocks.len());
        for (k, (section, block)) in file.blocks.iter().zip(blocks).enumerate() {
            let variant_law = own.and_then(|a| a.law);
            let law = variant_law
                .or(section.law)
                .or(controller.and_then(|a| a.law))
                .unwrap_or_default();
            let law_key = if variant_law.is_some() {
                format!("{key}.law")
            } else {
                format!("blocks[{k}].law")
            };
            laws.push(match law {
                LawSpec::Gradient => BlockLaw::Gradient,
                LawSpec::Projection => BlockLaw::Projection(sets[k].clone()),
                LawSpec::Natural => {
                    if !matches!(block, ParameterBlock::RigidBody { .. }) {
                        return Err(ctx.invalid(
                            &law_key,
                            format!(
                                "\"natural\" applies to rigid_body blocks; block '{}' is \"{}\" (use \"projection\")",
                                section.name, section.kind
                            ),
                        ));
                    }
                    let gain = section.natural_gain.ok_or_else(|| {
                        ctx.invalid(
                            &format!("blocks[{k}].natural_gain"),
                            "is missing: the natural law needs its gain gamma (> 0)",
                        )
                    })?;
                    BlockLaw::Natural { gain }
                }
            });
        }
        let leakage = match options.leakage {
            None | Some(LeakageSpec::None) => Leakage::None,
            Some(LeakageSpec::Sigma { sigma }) => Leakage::Sigma {
                sigma: ctx.positive(&format!("{key}.leakage.sigma"), sigma)?,
            },
            Some(LeakageSpec::E { nu }) => Leakage::E {
                nu: ctx.positive(&format!("{key}.leakage.nu"), nu)?,
            },
        };
        let prior = match &options.prior {
            None | Some(PriorSpec::Named(PriorName::Initial)) => None,
            Some(PriorSpec::Named(PriorName::Zero)) => Some(vec![0.0; np]),
            Some(PriorSpec::Values(v)) => {
                if v.len() != np {
                    return Err(ctx.invalid(
                        &format!("{key}.prior"),
                        format!("has {} entries; expected {np} (one per parameter)", v.len()),
                    ));
                }
                ctx.finite_list(&format!("{key}.prior"), v)?;
                Some(v.clone())
            }
        };
        let dead_zone = match options.dead_zone {
            Some(d) => Some(ctx.positive(&format!("{key}.dead_zone"), d)?),
            None => None,
        };
        let anti_windup = match options.anti_windup.unwrap_or_default() {
            AntiWindupSpec::Off => AntiWindup::Off,
            AntiWindupSpec::Pause => AntiWindup::Pause,
            AntiWindupSpec::ExcludeLimitedJoints => AntiWindup::ExcludeLimitedJoints,
        };
        if anti_windup != AntiWindup::Off && file.supervisor.is_none() {
            return Err(ctx.invalid(
                &format!("{key}.anti_windup"),
                "reacts to the supervisor's limits; it needs a [supervisor]",
            ));
        }
        out.push(AdaptationConfig {
            laws,
            leakage,
            prior,
            dead_zone,
            anti_windup,
        });
    }
    Ok(out)
}

fn per_motor(
    ctx: &Ctx,
    key: &str,
    value: &Option<PerMotor>,
    motors: usize,
) -> Result<Option<Vec<f64>>, ScenarioError> {
    match value {
        None => Ok(None),
        Some(PerMotor::All(x)) => {
            ctx.non_negative(key, *x)?;
            Ok(Some(vec![*x; motors]))
        }
        Some(PerMotor::Each(v)) => {
            if v.len() != motors {
                return Err(ctx.invalid(
                    key,
                    format!("has {} entries; expected {motors} (one per motor)", v.len()),
                ));
            }
            for (i, x) in v.iter().enumerate() {
                ctx.non_negative(&format!("{key}[{i}]"), *x)?;
            }
            Ok(Some(v.clone()))
        }
    }
}

/// The controlled coordinate (index into the controlled coordinates) motor `i` drives one to
/// one: row `i` of `J_u` has a single nonzero entry, 1, on a controlled coordinate.
fn driven_coordinate(
    motor_jacobian: &DMatrix<f64>,
    i: usize,
    controlled: &[usize],
) -> Option<usize> {
    let row = motor_jacobian.row(i);
    let mut nonzero = row.iter().enumerate().filter(|(_, v)| **v != 0.0);
    let (j, v) = nonzero.next()?;
    if nonzero.next().is_some() || *v != 1.0 {
        return None;
    }
    controlled.iter().position(|&c| c == j)
}

/// A limit that is not `+-inf` in the model.
fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

/// The supervisor of the scenario, one channel per motor (module doc).
pub(super) fn supervisor(
    ctx: &Ctx,
    section: &SupervisorSection,
    model: &Model,
    motor_jacobian: &DMatrix<f64>,
    motor_names: &[String],
    controlled: &[usize],
) -> Result<SupervisorConfig, ScenarioError> {
    let nu = motor_names.len();
    let from_model = section.limits_from_model.unwrap_or(true);
    let margin = ctx.non_negative("supervisor.soft_margin", section.soft_margin.unwrap_or(0.0))?;
    let list =
        |key: &str, v: &Option<PerMotor>| per_motor(ctx, &format!("supervisor.{key}"), v, nu);
    let torque_limit = list("torque_limit", &section.torque_limit)?;
    let rate_limit = list("torque_rate_limit", &section.torque_rate_limit)?;
    let velocity_limit = list("velocity_limit", &section.velocity_limit)?;
    let position_gain = list("position_gain", &section.position_gain)?;
    let velocity_gain = list("velocity_gain", &section.velocity_gain)?;
    let brake = list("brake_damping", &section.brake_damping)?;
    let hold = list("hold_stiffness", &section.hold_stiffness)?;
    for (k, j) in section.joints.iter().enumerate() {
        if !motor_names.contains(&j.motor) {
            return Err(ctx.invalid(
                &format!("supervisor.joints[{k}].motor"),
                format!(
                    "'{}' is not a motor; motors: {}",
                    j.motor,
                    motor_names.join(", ")
                ),
            ));
        }
        if section.joints[..k].iter().any(|o| o.motor == j.motor) {
            return Err(ctx.invalid(
                &format!("supervisor.joints[{k}].motor"),
                format!("motor '{}' is listed twice", j.motor),
            ));
        }
    }
    let limits = model.joint_limits();
    let mut joints = Vec::with_capacity(nu);
    for (i, motor) in motor_names.iter().enumerate() {
        let entry = section.joints.iter().position(|j| &j.motor == motor);
        let key = match entry {
            Some(k) => format!("supervisor.joints[{k}]"),
            None => "supervisor".to_string(),
        };
        let own = entry.map(|k| &section.joints[k]);
        let coordinate = driven_coordinate(motor_jacobian, i, controlled);
        let model_limits = coordinate
            .filter(|_| from_model)
            .map(|c| limits[controlled[c]]);
        let pick = |own: Option<f64>, all: &Option<Vec<f64>>, model: Option<f64>| {
            own.or(all.as_ref().map(|v| v[i])).or(model)
        };
        let effort = pick(
            own.and_then(|j| j.torque_limit),
            &torque_limit,
            model_limits.and_then(|l| finite(l.effort)),
        );
        let velocity = pick(
            own.and_then(|j| j.velocity_limit),
            &velocity_limit,
            model_limits.and_then(|l| finite(l.velocity)),
        );
        let lower = own
            .and_then(|j| j.lower)
            .or(model_limits.and_then(|l| finite(l.lower)));
        let upper = own
            .and_then(|j| j.upper)
            .or(model_limits.and_then(|l| finite(l.upper)));
        for (what, v) in [
            ("torque_limit", own.and_then(|j| j.torque_limit)),
            ("torque_rate_limit", own.and_then(|j| j.torque_rate_limit)),
            ("velocity_limit", own.and_then(|j| j.velocity_limit)),
        ] {
            if let Some(v) = v {
                ctx.positive(&format!("{key}.{what}"), v)?;
            }
        }
        for (what, v) in [
            ("lower", own.and_then(|j| j.lower)),
            ("upper", own.and_then(|j| j.upper)),
        ] {
            if let Some(v) = v {
                ctx.finite(&format!("{key}.{what}"), v)?;
            }
        }
        if lower.is_some() != upper.is_some()
            && own.is_some_and(|j| j.lower.is_some() || j.upper.is_some())
        {
            return Err(ctx.invalid(&key, "a joint range needs both lower and upper"));
        }
        let ranged = lower.is_some() && upper.is_some();
        let needs_coordinate = ranged
            || velocity.is_some()
            || brake.as_ref().is_some_and(|b| b[i] > 0.0)
            || hold.as_ref().is_some_and(|h| h[i] > 0.0);
        let coordinate = match coordinate {
            Some(c) => c,
            None if needs_coordinate => {
                return Err(ctx.invalid(
                    &key,
                    format!(
                        "motor '{motor}' does not drive one controlled coordinate one to one (its row of J_u); a joint range, a velocity limit, brake_damping and hold_stiffness need such a motor"
                    ),
                ))
            }
            None => 0,
        };
        let mut joint =
            JointLimits::from_urdf_limit(coordinate, lower, upper, effort, velocity, margin);
        if let (Some(l), Some(u)) = (lower, upper) {
            if l + margin >= u - margin || !(l.is_finite() && u.is_finite()) {
                return Err(ctx.invalid(
                    &key,
                    format!(
                        "motor '{motor}': the range [{l}, {u}] shrunk by soft_margin = {margin} on each side is empty"
                    ),
                ));
            }
        }
        joint.torque_rate_limit = own
            .and_then(|j| j.torque_rate_limit)
            .or(rate_limit.as_ref().map(|v| v[i]));
        let gain = |what: &str, all: &Option<Vec<f64>>| -> Result<f64, ScenarioError> {
            match all {
                Some(v) => Ok(v[i]),
                None => Err(ctx.invalid(
                    &format!("supervisor.{what}"),
                    format!(
                        "is missing: motor '{motor}' has a joint range or a velocity limit (from the model or this file), which needs position_gain (1/s) and velocity_gain (N m s/rad) > 0; or set limits_from_model = false"
                    ),
                )),
            }
        };
        if ranged {
            joint.position_gain = gain("position_gain", &position_gain)?;
        }
        if ranged || velocity.is_some() {
            joint.velocity_gain = gain("velocity_gain", &velocity_gain)?;
        }
        joint.brake_damping = brake.as_ref().map_or(0.0, |v| v[i]);
        joint.hold_stiffness = hold.as_ref().map_or(0.0, |v| v[i]);
        joints.push(joint);
    }
    let safe_state = match section.safe_state {
        SafeStateSpec::ZeroTorque => SafeState::ZeroTorque,
        SafeStateSpec::DampingBrake => SafeState::DampingBrake,
        SafeStateSpec::Hold => SafeState::Hold,
    };
    for (what, needed) in [
        ("brake_damping", safe_state == SafeState::DampingBrake),
        ("hold_stiffness", safe_state == SafeState::Hold),
    ] {
        let given = if what == "brake_damping" {
            &brake
        } else {
            &hold
        };
        if needed && given.as_ref().is_none_or(|v| v.iter().any(|x| *x <= 0.0)) {
            return Err(ctx.invalid(
                &format!("supervisor.{what}"),
                format!(
                    "the safe state {:?} needs {what} > 0 for every motor",
                    section.safe_state
                ),
            ));
        }
    }
    let recovery = match &section.recovery {
        None | Some(RecoverySpec::Latch(_)) => Recovery::Latch,
        Some(RecoverySpec::AfterValidPeriods {
            after_valid_periods,
        }) => {
            if *after_valid_periods == 0 {
                return Err(ctx.invalid(
                    "supervisor.recovery",
                    "after_valid_periods must be >= 1 (or \"latch\")",
                ));
            }
            Recovery::AfterValidPeriods(*after_valid_periods)
        }
    };
    let max_measurement_age = match section.max_measurement_age_s {
        Some(a) => Some(ctx.positive("supervisor.max_measurement_age_s", a)?),
        None => None,
    };
    let max_constraint_residual = match section.max_constraint_residual {
        Some(r) => Some(ctx.positive("supervisor.max_constraint_residual", r)?),
        None => None,
    };
    Ok(SupervisorConfig {
        joints,
        watchdog: Watchdog {
            max_measurement_age,
            require_time_advance: section.require_time_advance.unwrap_or(true),
        },
        max_constraint_residual,
        safe_state,
        recovery,
    })
}

/// The injected sensor faults, checked against the run and the controlled coordinates.
pub(super) fn sensor_faults(
    ctx: &Ctx,
    file: &ScenarioFile,
    controlled_names: &[String],
    end_s: f64,
) -> Result<Vec<SensorFault>, ScenarioError> {
    let mut out = Vec::with_capacity(file.sensor_faults.len());
    for (k, f) in file.sensor_faults.iter().enumerate() {
        let key = format!("sensor_faults[{k}]");
        let start = ctx.non_negative(&format!("{key}.start_s"), f.start_s)?;
        let end = ctx.finite(&format!("{key}.end_s"), f.end_s)?;
        if !(start < end && start <= end_s) {
            return Err(ctx.invalid(
                &key,
                format!("[{start}, {end}) s must satisfy start < end and start inside the run [0, {end_s}] s"),
            ));
        }
        let coordinate = match &f.coordinate {
            None => 0,
            Some(name) => controlled_names
                .iter()
                .position(|c| c == name)
                .ok_or_else(|| {
                    ctx.invalid(
                        &format!("{key}.coordinate"),
                        format!(
                            "'{name}' is not a controlled coordinate; allowed: {}",
                            controlled_names.join(", ")
                        ),
                    )
                })?,
        };
        out.push(SensorFault {
            kind: f.kind,
            start_s: start,
            end_s: end,
            coordinate,
        });
    }
    Ok(out)
}
