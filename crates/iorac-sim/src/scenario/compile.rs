//! The compile stage: a parsed [`ScenarioFile`] is validated and built into an immutable
//! [`RunDescription`]. Models are loaded, every name is resolved, every number is checked
//! (finite, sign, range, relations between keys), the signals are built and one controller
//! per feedback variant is constructed once, so that every error is reported before the
//! simulation starts, naming the file, the line and the key.

// `ScenarioError` is returned once per scenario load (never in a loop); its size does not
// matter and its variants hold their sources by value.
#![allow(clippy::result_large_err)]

use std::path::{Path, PathBuf};

use iorac_control::{blocks_from_entries, ControlError, DampingVelocity, Feedback, Gains};
use iorac_dynamics::input::{read_text_file, MAX_MODEL_FILE_BYTES};
use iorac_dynamics::model_file::{
    build_constraints, build_model_with_warnings, controller_model as nominal_model,
    parse_model_file, ModelFile, UncertainEntry,
};
use iorac_dynamics::urdf::{load_urdf_file, UrdfOptions};
use iorac_dynamics::{
    consistent_state, forward_kinematics, frame_pose, ConstrainedDynamicsSettings, Data,
    DynamicsError, Factorisation, Model, NewtonSettings, Pose, ReducedData, Reduction,
    Stabilisation, VelocityProduct,
};
use iorac_estimation::ekf::EkfCovariances;
use iorac_estimation::wki::{WkiSettings, WristGeometry};
use nalgebra::{DMatrix, DVector, SMatrix, Vector3, Vector4};

use super::description::{
    Closure, ControllerDescription, CoriolisForm, EstimatorDescription, FeedbackVariant,
    GeometryTargets, JwRule, MetricSettings, OutputSettings, PlantDescription, RunDescription,
    Signals, Timing, UserTorque, WarmupDescription,
};
use super::error::ScenarioError;
use super::file::{
    ActuationSection, AdaptSpec, AmplitudeSpec, BlockSection, EstimatorSection, FactorisationSpec,
    FeedbackKind, FeedbackSection, JwSpec, ScenarioFile, SignalSection, VelocityProductSpec,
};
use super::location::SourceText;
use super::matrix::MatrixSpec;
use crate::signals::{AmplitudeConfig, MultiSine, SignalConfig};

/// Largest number of plant steps of a run (or of a warm-up).
pub const MAX_STEPS: f64 = 1e9;

/// Compile context: the file's name and text for locations.
pub(super) struct Ctx<'a> {
    path: &'a Path,
    source: &'a SourceText,
}

impl Ctx<'_> {
    pub(super) fn invalid(&self, key: &str, message: impl Into<String>) -> ScenarioError {
        ScenarioError::Invalid {
            location: self.source.location(key),
            key: key.to_string(),
            message: message.into(),
        }
    }
    pub(super) fn model(&self, key: &str, source: DynamicsError) -> ScenarioError {
        ScenarioError::Model {
            location: self.source.location(key),
            key: key.to_string(),
            source,
        }
    }
    pub(super) fn control(&self, key: &str, source: ControlError) -> ScenarioError {
        ScenarioError::Control {
            location: self.source.location(key),
            key: key.to_string(),
            source,
        }
    }
    fn base_dir(&self) -> &Path {
        self.path.parent().unwrap_or_else(|| Path::new("."))
    }
    pub(super) fn finite(&self, key: &str, v: f64) -> Result<f64, ScenarioError> {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(self.invalid(key, format!("{v} is not finite; give a finite number")))
        }
    }
    pub(super) fn positive(&self, key: &str, v: f64) -> Result<f64, ScenarioError> {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(self.invalid(key, format!("{v} must be finite and > 0")))
        }
    }
    pub(super) fn non_negative(&self, key: &str, v: f64) -> Result<f64, ScenarioError> {
        if v.is_finite() && v >= 0.0 {
            Ok(v)
        } else {
            Err(self.invalid(key, format!("{v} must be finite and >= 0")))
        }
    }
    pub(super) fn finite_list(&self, key: &str, v: &[f64]) -> Result<(), ScenarioError> {
        match v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
            Some((i, x)) => Err(self.invalid(
                &format!("{key}[{i}]"),
                format!("{x} is not finite; give finite numbers"),
            )),
            None => Ok(()),
        }
    }
    pub(super) fn matrix(
        &self,
        key: &str,
        spec: &MatrixSpec,
        rows: usize,
        cols: usize,
    ) -> Result<DMatrix<f64>, ScenarioError> {
        let m = spec.to_matrix(cols).map_err(|e| self.invalid(key, e))?;
        if m.nrows() != rows {
            return Err(self.invalid(
                key,
                format!("is {} x {}; expected {rows} x {cols}", m.nrows(), m.ncols()),
            ));
        }
        Ok(m)
    }
}

fn check_name(ctx: &Ctx, key: &str, name: &str) -> Result<(), ScenarioError> {
    if name.is_empty()
        || name
            .chars()
            .any(|c| !(c.is_ascii_alphanumeric() || c == '_' || c == '-'))
    {
        return Err(ctx.invalid(
            key,
            format!("'{name}' must be non-empty and use only letters, digits, '_' and '-'"),
        ));
    }
    Ok(())
}

/// A model file loaded for a scenario: the model, and for TOML files the description it was
/// built from (with its closures).
struct LoadedModel {
    path: PathBuf,
    model: Model,
    file: Option<ModelFile>,
    closure: Option<Closure>,
}

/// Loads the model at `relative` (a URDF or a TOML model description); `uncertain` are the
/// scenario's blocks, whose bodies stay bodies when fixed links are merged. Warnings (e.g. a
/// non-physical inertia loaded on request) are appended to `warnings`.
fn load_model(
    ctx: &Ctx,
    key: &str,
    relative: &str,
    uncertain: &[UncertainEntry],
    warnings: &mut Vec<String>,
) -> Result<LoadedModel, ScenarioError> {
    let path = ctx.base_dir().join(relative);
    let err = |e: DynamicsError| ctx.model(key, e);
    if !path.is_file() {
        return Err(err(DynamicsError::ModelFile {
            location: path.display().to_string(),
            message: "the model file does not exist (paths are relative to the scenario file)"
                .into(),
        }));
    }
    let is_urdf = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("urdf"));
    if is_urdf {
        let options = UrdfOptions {
            keep_links: uncertain.iter().filter_map(|u| u.body.clone()).collect(),
            ..UrdfOptions::default()
        };
        let loaded = load_urdf_file(&path, &options).map_err(err)?;
        warnings.extend(
            loaded
                .warnings
                .iter()
                .map(|w| format!("{}: {w}", path.display())),
        );
        return Ok(LoadedModel {
            path,
            model: loaded.model,
            file: None,
            closure: None,
        });
    }
    let source = path.display().to_string();
    let text = read_text_file(&path, MAX_MODEL_FILE_BYTES).map_err(|message| {
        err(DynamicsError::ModelFile {
            location: source.clone(),
            message,
        })
    })?;
    let mut file = parse_model_file(&text, &source).map_err(err)?;
    // The scenario's uncertain bodies stay bodies like the file's own [[uncertain]] ones.
    file.uncertain.extend(uncertain.iter().cloned());
    let model_dir = path.parent().unwrap_or_else(|| Path::new("."));
    let (model, w) = build_model_with_warnings(&file, &source, model_dir).map_err(err)?;
    warnings.extend(w.iter().map(|w| format!("{source}: {w}")));
    let closure = closure_of(&file, &model, &source, None).map_err(err)?;
    Ok(LoadedModel {
        path,
        model,
        file: Some(file),
        closure,
    })
}

/// The closure of a model description (`None` without constraints); `skip` leaves out one
/// joint constraint by name (it is replaced by the caller).
pub(crate) fn closure_of(
    file: &ModelFile,
    model: &Model,
    source: &str,
    skip: Option<&str>,
) -> Result<Option<Closure>, DynamicsError> {
    if file.closures.is_empty() && file.joint_constraints.is_empty() {
        if file.reduction.is_some() {
            return Err(DynamicsError::ModelFile {
                location: source.to_string(),
                message: "[reduction] needs [[closures]] or [[joint_constraints]]".into(),
            });
        }
        return Ok(None);
    }
    let mut kept = file.clone();
    if let Some(name) = skip {
        kept.joint_constraints.retain(|c| c.name != name);
    }
    let (constraints, independent) = build_constraints(&kept, model, source)?;
    let independent = independent.ok_or_else(|| DynamicsError::ModelFile {
        location: source.to_string(),
        message: "a closed-chain model needs a [reduction] table naming its independent joints"
            .into(),
    })?;
    let reduction = Reduction::new(model, constraints.clone(), &independent)?;
    Ok(Some(Closure {
        constraints,
        reduction,
    }))
}

fn timing(ctx: &Ctx, file: &ScenarioFile) -> Result<Timing, ScenarioError> {
    let t = &file.timing;
    let sim = ctx.positive("timing.sim_rate_hz", t.sim_rate_hz)?;
    let control = ctx.positive("timing.control_rate_hz", t.control_rate_hz)?;
    let duration = ctx.positive("timing.duration_s", t.duration_s)?;
    let ratio = sim / control;
    let every = ratio.round();
    if every < 1.0 || (ratio - every).abs() > 1e-9 * ratio {
        return Err(ctx.invalid(
            "timing.control_rate_hz",
            format!(
                "{control} Hz does not divide the sim rate {sim} Hz; sim_rate_hz / control_rate_hz must be an integer >= 1"
            ),
        ));
    }
    let steps = (duration * sim).round();
    if !(1.0..=MAX_STEPS).contains(&steps) {
        return Err(ctx.invalid(
            "timing.duration_s",
            format!("{duration} s at {sim} Hz gives {steps} steps; allowed 1 ..= 1e9"),
        ));
    }
    Ok(Timing {
        sim_rate_hz: sim,
        control_rate_hz: control,
        duration_s: duration,
        step: 1.0 / sim,
        control_every: every as usize,
        samples: steps as usize + 1,
    })
}

/// The controlled coordinates of a model: every joint of a tree, the independent
/// coordinates of a closed chain.
fn controlled_of(model: &Model, closure: &Option<Closure>) -> Vec<usize> {
    match closure {
        Some(c) => c.reduction.independent().to_vec(),
        None => (0..model.nq()).collect(),
    }
}

fn motors(
    ctx: &Ctx,
    a: &ActuationSection,
    model: &Model,
) -> Result<(DMatrix<f64>, Vec<String>), ScenarioError> {
    let n = model.nq();
    match (&a.joints, &a.input_jacobian) {
        (Some(_), Some(_)) => Err(ctx.invalid(
            "actuation",
            "give either joints or input_jacobian, not both",
        )),
        (Some(joints), None) => {
            if joints.is_empty() {
                return Err(ctx.invalid("actuation.joints", "needs at least one joint"));
            }
            let mut m = DMatrix::zeros(joints.len(), n);
            for (k, name) in joints.iter().enumerate() {
                let c = model.coordinate_index(name).map_err(|_| {
                    ctx.invalid(
                        &format!("actuation.joints[{k}]"),
                        format!(
                            "the plant has no moving joint '{name}'; joints: {}",
                            model.coordinate_names().join(", ")
                        ),
                    )
                })?;
                if joints[..k].contains(name) {
                    return Err(ctx.invalid(
                        &format!("actuation.joints[{k}]"),
                        format!("joint '{name}' is listed twice"),
                    ));
                }
                m[(k, c)] = 1.0;
            }
            Ok((m, joints.clone()))
        }
        (None, Some(spec)) => {
            let m = spec
                .to_matrix(n)
                .map_err(|e| ctx.invalid("actuation.input_jacobian", e))?;
            let names = (1..=m.nrows()).map(|k| format!("u{k}")).collect();
            Ok((m, names))
        }
        (None, None) => Ok((DMatrix::identity(n, n), model.coordinate_names())),
    }
}

fn user_torques(
    ctx: &Ctx,
    file: &ScenarioFile,
    model: &Model,
) -> Result<Vec<UserTorque>, ScenarioError> {
    let mut out = Vec::new();
    for (k, u) in file.user_torques.iter().enumerate() {
        let key = format!("user_torques[{k}]");
        check_name(ctx, &format!("{key}.name"), &u.name)?;
        if file.user_torques[..k].iter().any(|o| o.name == u.name) {
            return Err(ctx.invalid(&format!("{key}.name"), "names must be unique"));
        }
        let frame = |which: &str, name: &str| {
            model.frame_index(name).map_err(|_| {
                ctx.invalid(
                    &format!("{key}.{which}"),
                    format!("the plant has no frame '{name}'"),
                )
            })
        };
        let axis = Vector3::from(u.axis);
        ctx.finite_list(&format!("{key}.axis"), &u.axis)?;
        let norm = axis.norm();
        if norm <= 1e-12 {
            return Err(ctx.invalid(&format!("{key}.axis"), "must not be zero"));
        }
        out.push(UserTorque {
            name: u.name.clone(),
            body_frame: frame("body_frame", &u.body_frame)?,
            axis_frame: frame("axis_frame", &u.axis_frame)?,
            axis: axis / norm,
        });
    }
    Ok(out)
}

fn initial_state(
    ctx: &Ctx,
    file: &ScenarioFile,
    plant: &LoadedModel,
    controlled: &[usize],
) -> Result<Vec<f64>, ScenarioError> {
    let n = plant.model.nq();
    let m = controlled.len();
    let what = if plant.closure.is_some() {
        "independent coordinates"
    } else {
        "joints"
    };
    let read = |key: &str, v: &Option<Vec<f64>>| -> Result<Vec<f64>, ScenarioError> {
        match v {
            None => Ok(vec![0.0; m]),
            Some(v) => {
                if v.len() != m {
                    return Err(ctx.invalid(
                        key,
                        format!("has {} entries; the plant has {m} {what}", v.len()),
                    ));
                }
                ctx.finite_list(key, v)?;
                Ok(v.clone())
            }
        }
    };
    let q_c = read("initial.q", &file.initial.q)?;
    let qdot_c = read("initial.qdot", &file.initial.qdot)?;
    let mut x = vec![0.0; 2 * n];
    for (k, &c) in controlled.iter().enumerate() {
        x[c] = q_c[k];
        x[n + c] = qdot_c[k];
    }
    match &plant.closure {
        None => {
            if file.initial.solve_closure.is_some() {
                return Err(ctx.invalid(
                    "initial.solve_closure",
                    "only allowed for closed-chain plants",
                ));
            }
        }
        Some(closure) if file.initial.solve_closure.unwrap_or(true) => {
            let (q, qdot) = x.split_at_mut(n);
            let mut rd = ReducedData::new(&plant.model, &closure.reduction);
            consistent_state(
                &plant.model,
                &closure.reduction,
                &mut rd,
                q,
                &qdot_c,
                qdot,
                &NewtonSettings::default(),
            )
            .map_err(|e| ctx.model("initial", e))?;
        }
        Some(_) => {}
    }
    Ok(x)
}

/// Builds a signal of `rows` rows; `base_seed + seed_offset` draws seeded amplitudes.
fn signal(
    ctx: &Ctx,
    key: &str,
    s: &SignalSection,
    rows: usize,
    base_seed: u64,
) -> Result<(MultiSine, Option<u64>), ScenarioError> {
    let dims_of = |dims: Option<usize>| -> Result<usize, ScenarioError> {
        match dims {
            Some(d) if d != rows => Err(ctx.invalid(
                &format!("{key}.amplitudes.dims"),
                format!("is {d}; this signal drives {rows} rows"),
            )),
            _ => Ok(rows),
        }
    };
    let (amplitudes, seed) = match &s.amplitudes {
        AmplitudeSpec::Seeded { base, dims, seed } => {
            let seed = match seed {
                Some(seed) => *seed,
                None => base_seed.wrapping_add(s.seed_offset.unwrap_or(0)),
            };
            (
                AmplitudeConfig::Seeded {
                    dims: dims_of(*dims)?,
                    base: *base,
                    seed,
                },
                Some(seed),
            )
        }
        AmplitudeSpec::MatlabStream { base, dims, skip } => (
            AmplitudeConfig::MatlabStream {
                dims: dims_of(*dims)?,
                base: *base,
                skip: *skip,
            },
            None,
        ),
        AmplitudeSpec::Explicit { sine, cosine } => {
            if sine.len() != rows || cosine.len() != rows {
                return Err(ctx.invalid(
                    &format!("{key}.amplitudes"),
                    format!(
                        "sine has {} rows and cosine {}; this signal drives {rows} rows",
                        sine.len(),
                        cosine.len()
                    ),
                ));
            }
            if s.seed_offset.is_some() {
                return Err(ctx.invalid(
                    &format!("{key}.seed_offset"),
                    "only allowed with seeded amplitudes",
                ));
            }
            (
                AmplitudeConfig::Explicit {
                    sine: sine.clone(),
                    cosine: cosine.clone(),
                },
                None,
            )
        }
    };
    for (what, v) in [("scale", &s.scale), ("offset", &s.offset)] {
        if let Some(v) = v {
            if v.len() != rows {
                return Err(ctx.invalid(
                    &format!("{key}.{what}"),
                    format!("has {} entries; this signal drives {rows} rows", v.len()),
                ));
            }
        }
    }
    let config = SignalConfig {
        frequencies: s.frequencies.clone(),
        amplitudes,
        scale: s.scale.clone(),
        offset: s.offset.clone(),
    };
    let built = config
        .build()
        .map_err(|e| ctx.invalid(key, e.to_string()))?;
    Ok((built, seed))
}

fn entry_of(b: &BlockSection) -> UncertainEntry {
    UncertainEntry {
        kind: b.kind.clone(),
        name: b.name.clone(),
        body: b.body.clone(),
        vertices: b.vertices.clone(),
        joints: b.joints.clone(),
        frequencies_hz: b.frequencies.as_ref().map(|f| f.values()),
        nominal: b.nominal.clone(),
    }
}

/// Blocks, names, p_true, p_hat0, adapt and the Gamma^-1 of the `[[blocks]]`.
struct CompiledBlocks {
    blocks: Vec<iorac_control::ParameterBlock>,
    p_true: Vec<f64>,
    p_hat0: Vec<f64>,
    adapt: Vec<bool>,
    gamma_diagonals: Vec<Option<Vec<f64>>>,
}

/// The blocks of the scenario on the controller's `model`; a rigid-body block without
/// `p_true` takes the plant's inertia minus the nominal one (when `plant` has the body).
fn blocks(
    ctx: &Ctx,
    file: &ScenarioFile,
    model: &Model,
    plant: &Model,
) -> Result<CompiledBlocks, ScenarioError> {
    let mut out = CompiledBlocks {
        blocks: Vec::new(),
        p_true: Vec::new(),
        p_hat0: Vec::new(),
        adapt: Vec::new(),
        gamma_diagonals: Vec::new(),
    };
    for (k, b) in file.blocks.iter().enumerate() {
        let key = format!("blocks[{k}]");
        check_name(ctx, &format!("{key}.name"), &b.name)?;
        if file.blocks[..k].iter().any(|o| o.name == b.name) {
            return Err(ctx.invalid(
                &format!("{key}.name"),
                format!(
                    "block name '{}' is used twice; names must be unique",
                    b.name
                ),
            ));
        }
        let is_bmflc = b.kind == "bmflc";
        if !is_bmflc && (b.frequencies.is_some() || b.time_in_regressor.is_some()) {
            return Err(ctx.invalid(
                &key,
                "frequencies and time_in_regressor belong to kind = \"bmflc\"",
            ));
        }
        if let Some(f) = &b.frequencies {
            let values = f.values();
            if values.is_empty() || values.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
                return Err(ctx.invalid(
                    &format!("{key}.frequencies"),
                    "needs at least one finite frequency > 0 Hz",
                ));
            }
        }
        let entry = entry_of(b);
        let block = blocks_from_entries(
            model,
            std::slice::from_ref(&entry),
            b.time_in_regressor.unwrap_or(true),
        )
        .map_err(|e| match e {
            ControlError::Block { message, .. } => ctx.invalid(&key, message),
            other => ctx.invalid(&key, other.to_string()),
        })?
        .remove(0);
        let n = block.len();
        for (what, v) in [("p_true", &b.p_true), ("p_hat0", &b.p_hat0)] {
            if let Some(v) = v {
                if v.len() != n {
                    return Err(ctx.invalid(
                        &format!("{key}.{what}"),
                        format!("has {} entries, the block has {n} parameters", v.len()),
                    ));
                }
                ctx.finite_list(&format!("{key}.{what}"), v)?;
            }
        }
        let same_body = |i: usize| {
            plant.bodies().get(i).map(|x| &x.name) == model.bodies().get(i).map(|x| &x.name)
        };
        let offset = match &block {
            iorac_control::ParameterBlock::RigidBody { body, .. } if same_body(*body) => {
                block.true_offset(plant, model)
            }
            _ => None,
        };
        out.p_true.extend(
            b.p_true
                .clone()
                .or(offset)
                .unwrap_or_else(|| vec![f64::NAN; n]),
        );
        out.p_hat0
            .extend(b.p_hat0.clone().unwrap_or_else(|| vec![0.0; n]));
        match &b.adapt {
            None | Some(AdaptSpec::All(true)) => out.adapt.extend(std::iter::repeat_n(true, n)),
            Some(AdaptSpec::All(false)) => out.adapt.extend(std::iter::repeat_n(false, n)),
            Some(AdaptSpec::Each(v)) => {
                if v.len() != n {
                    return Err(ctx.invalid(
                        &format!("{key}.adapt"),
                        format!("has {} flags, the block has {n} parameters", v.len()),
                    ));
                }
                out.adapt.extend(v.iter().copied());
            }
        }
        out.gamma_diagonals.push(match &b.gamma_inv {
            None => None,
            Some(MatrixSpec::Scalar(s)) => Some(vec![*s; n]),
            Some(MatrixSpec::Diagonal(d)) if d.len() == n => Some(d.clone()),
            Some(_) => {
                return Err(ctx.invalid(
                    &format!("{key}.gamma_inv"),
                    format!(
                        "a block's gamma_inv is a number or a list of {n} numbers (its diagonal)"
                    ),
                ))
            }
        });
        out.blocks.push(block);
    }
    Ok(out)
}

fn gamma_inverse(
    ctx: &Ctx,
    file: &ScenarioFile,
    compiled: &CompiledBlocks,
    np: usize,
) -> Result<DMatrix<f64>, ScenarioError> {
    let per_block = compiled.gamma_diagonals.iter().any(Option::is_some);
    match (&file.controller.gamma_inv, per_block) {
        (Some(_), true) => Err(ctx.invalid(
            "controller.gamma_inv",
            "give Gamma^-1 either here (over all parameters) or per block, not both",
        )),
        (Some(spec), false) => ctx.matrix("controller.gamma_inv", spec, np, np),
        (None, true) => {
            let mut diagonal = Vec::with_capacity(np);
            for (k, (d, b)) in compiled
                .gamma_diagonals
                .iter()
                .zip(&compiled.blocks)
                .enumerate()
            {
                let d = d.as_ref().ok_or_else(|| {
                    ctx.invalid(
                        &format!("blocks[{k}].gamma_inv"),
                        format!(
                            "block '{}' has no gamma_inv while other blocks have one; give it for every block",
                            b.name()
                        ),
                    )
                })?;
                ctx.finite_list(&format!("blocks[{k}].gamma_inv"), d)?;
                diagonal.extend_from_slice(d);
            }
            Ok(DMatrix::from_diagonal(&DVector::from_vec(diagonal)))
        }
        (None, false) if np == 0 => Ok(DMatrix::zeros(0, 0)),
        (None, false) => Err(ctx.invalid(
            "controller.gamma_inv",
            "is missing: give Gamma^-1 over all parameters here or a gamma_inv in every block",
        )),
    }
}

fn variants(
    ctx: &Ctx,
    file: &ScenarioFile,
    m: usize,
) -> Result<Vec<FeedbackVariant>, ScenarioError> {
    let sections = if file.feedback.is_empty() {
        vec![FeedbackSection {
            name: "iorac".into(),
            kind: FeedbackKind::Iorac,
            switching_gain: None,
            sharpness: None,
            adaptation: None,
        }]
    } else {
        file.feedback.clone()
    };
    let mut out = Vec::with_capacity(sections.len());
    for (k, f) in sections.iter().enumerate() {
        let key = format!("feedback[{k}]");
        check_name(ctx, &format!("{key}.name"), &f.name)?;
        if sections[..k].iter().any(|o| o.name == f.name) {
            return Err(ctx.invalid(&format!("{key}.name"), "feedback names must be unique"));
        }
        let feedback = match f.kind {
            FeedbackKind::Iorac | FeedbackKind::Pd => {
                if f.switching_gain.is_some() || f.sharpness.is_some() {
                    return Err(ctx.invalid(
                        &key,
                        "switching_gain and sharpness are only allowed with kind = \"smc\"",
                    ));
                }
                if f.kind == FeedbackKind::Iorac {
                    Feedback::IoRac
                } else {
                    Feedback::Pd
                }
            }
            FeedbackKind::Smc => {
                let (Some(k_s), Some(c_s)) = (&f.switching_gain, f.sharpness) else {
                    return Err(ctx.invalid(
                        &key,
                        "kind = \"smc\" needs switching_gain (one per controlled coordinate) and sharpness",
                    ));
                };
                if k_s.len() != m {
                    return Err(ctx.invalid(
                        &format!("{key}.switching_gain"),
                        format!(
                            "has {} entries; expected {m} (one per controlled coordinate)",
                            k_s.len()
                        ),
                    ));
                }
                Feedback::SlidingMode {
                    switching_gain: DVector::from_column_slice(k_s),
                    sharpness: c_s,
                }
            }
        };
        out.push(FeedbackVariant {
            name: f.name.clone(),
            feedback,
            adaptation: iorac_control::AdaptationConfig::default(),
        });
    }
    Ok(out)
}

fn covariance<const R: usize, const C: usize>(
    ctx: &Ctx,
    key: &str,
    spec: &Option<MatrixSpec>,
    default: SMatrix<f64, R, C>,
) -> Result<SMatrix<f64, R, C>, ScenarioError> {
    let Some(spec) = spec else {
        return Ok(default);
    };
    let m = ctx.matrix(key, spec, R, C)?;
    Ok(SMatrix::<f64, R, C>::from_fn(|i, j| m[(i, j)]))
}

/// The pose of `b` in the frame of `a` (both in world coordinates): `a^-1 b`.
fn relative(a: &Pose, b: &Pose) -> Pose {
    let rt = a.rotation.transpose();
    Pose::new(rt * b.rotation, rt * (b.translation - a.translation))
}

/// The true wrist geometry of the plant: `mu0`, `d0` = the wrist-base frame in the forearm
/// IMU frame, `d1` = the hand IMU frame in the wrist-base frame, at q = 0.
fn true_geometry(
    model: &Model,
    forearm_imu: usize,
    wrist_base: usize,
    hand_imu: usize,
) -> Result<WristGeometry, DynamicsError> {
    let mut data = Data::new(model);
    forward_kinematics(model, &mut data, &vec![0.0; model.nq()])?;
    let a = frame_pose(model, &data, forearm_imu)?;
    let base = frame_pose(model, &data, wrist_base)?;
    let hand = frame_pose(model, &data, hand_imu)?;
    let base_in_a = relative(&a, &base);
    let hand_in_base = relative(&base, &hand);
    let q = iorac_dynamics::constraints::quaternion_from_rotation(&base_in_a.rotation);
    Ok(WristGeometry {
        mu0: Vector4::new(q[0], q[1], q[2], q[3]),
        d0: base_in_a.translation,
        d1: hand_in_base.translation,
    })
}

fn estimator(
    ctx: &Ctx,
    e: &EstimatorSection,
    plant: &LoadedModel,
    controller: &LoadedModel,
    base_seed: u64,
) -> Result<EstimatorDescription, ScenarioError> {
    if e.kind != "wrist_identification" {
        return Err(ctx.invalid(
            "estimator.kind",
            format!(
                "'{}' is not an estimator; allowed: wrist_identification",
                e.kind
            ),
        ));
    }
    let pm = &plant.model;
    let cm = &controller.model;
    let plant_frame = |key: &str, name: &str| {
        pm.frame_index(name).map_err(|_| {
            ctx.invalid(
                &format!("estimator.{key}"),
                format!("the plant has no frame '{name}'"),
            )
        })
    };
    let forearm_imu = plant_frame("forearm_imu", &e.forearm_imu)?;
    let hand_imu = plant_frame("hand_imu", &e.hand_imu)?;
    let wrist_base = plant_frame("wrist_base", &e.wrist_base)?;
    let c = &e.coordinates;
    let mut coordinates = [0; 3];
    for (k, (which, name)) in [("rud", &c.rud), ("fe", &c.fe), ("sp", &c.sp)]
        .into_iter()
        .enumerate()
    {
        coordinates[k] = pm.coordinate_index(name).map_err(|_| {
            ctx.invalid(
                &format!("estimator.coordinates.{which}"),
                format!(
                    "the plant has no moving joint '{name}'; joints: {}",
                    pm.coordinate_names().join(", ")
                ),
            )
        })?;
    }
    let truth = true_geometry(pm, forearm_imu, wrist_base, hand_imu)
        .map_err(|err| ctx.model("estimator", err))?;
    let t = &e.controller_model;
    let body = |key: &str, name: &str| {
        cm.body_index(name).map_err(|_| {
            ctx.invalid(
                &format!("estimator.controller_model.{key}"),
                format!("the controller's model has no body '{name}'"),
            )
        })
    };
    let frames = |key: &str, names: &[String]| -> Result<Vec<usize>, ScenarioError> {
        names
            .iter()
            .enumerate()
            .map(|(k, n)| {
                cm.frame_index(n).map_err(|_| {
                    ctx.invalid(
                        &format!("estimator.controller_model.{key}[{k}]"),
                        format!("the controller's model has no frame '{n}'"),
                    )
                })
            })
            .collect()
    };
    let base_body = body("base_body", &t.base_body)?;
    let hand_body = body("hand_body", &t.hand_body)?;
    let imu = cm.frame_index(&e.forearm_imu).map_err(|_| {
        ctx.invalid(
            "estimator.forearm_imu",
            format!("the controller's model has no frame '{}'", e.forearm_imu),
        )
    })?;
    let imu_frame = &cm.frames()[imu];
    if imu_frame.body != cm.bodies()[base_body].parent {
        return Err(ctx.invalid(
            "estimator.controller_model.base_body",
            format!(
                "body '{}' must be attached to the body that carries the forearm IMU frame '{}'",
                t.base_body, e.forearm_imu
            ),
        ));
    }
    if let Some(name) = &t.coupling_constraint {
        let file = controller.file.as_ref();
        let found = file.is_some_and(|f| f.joint_constraints.iter().any(|c| &c.name == name));
        if !found {
            return Err(ctx.invalid(
                "estimator.controller_model.coupling_constraint",
                format!("the controller's model has no joint constraint '{name}'"),
            ));
        }
    }
    let mut settings = WkiSettings::default();
    let cv = &e.covariances;
    let d = &settings.covariances;
    let covariances = EkfCovariances {
        p0: covariance(ctx, "estimator.covariances.p0", &cv.p0, d.p0)?,
        q: covariance(ctx, "estimator.covariances.q", &cv.q, d.q)?,
        r: covariance(ctx, "estimator.covariances.r", &cv.r, d.r)?,
        q_base: covariance(ctx, "estimator.covariances.q_base", &cv.q_base, d.q_base)?,
        r_base: covariance(ctx, "estimator.covariances.r_base", &cv.r_base, d.r_base)?,
    };
    covariances
        .validate()
        .map_err(|err| ctx.invalid("estimator.covariances", err.to_string()))?;
    settings.covariances = covariances;
    let mut noise = Vec::new();
    let mut rows = 0;
    for (k, s) in e.noise.iter().enumerate() {
        let key = format!("estimator.noise[{k}]");
        let dims = match &s.amplitudes {
            AmplitudeSpec::Seeded { dims, .. } | AmplitudeSpec::MatlabStream { dims, .. } => {
                dims.unwrap_or(3)
            }
            AmplitudeSpec::Explicit { sine, .. } => sine.len(),
        };
        let (sig, _) = signal(ctx, &key, s, dims, base_seed)?;
        rows += sig.dims();
        noise.push(sig);
    }
    if !noise.is_empty() && rows != 6 {
        return Err(ctx.invalid(
            "estimator.noise",
            format!("has {rows} rows in all; the filter's measurement noise has 6 (displacement x, y, z in m, then orientation roll, pitch, yaw in rad)"),
        ));
    }
    let geometry_tolerance = ctx.non_negative(
        "estimator.geometry_tolerance",
        e.geometry_tolerance.unwrap_or(1e-6),
    )?;
    Ok(EstimatorDescription {
        settings,
        forearm_imu,
        hand_imu,
        coordinates,
        truth,
        targets: GeometryTargets {
            base_body,
            base_frames: frames("base_frames", &t.base_frames)?,
            hand_body,
            hand_frames: frames("hand_frames", &t.hand_frames)?,
            imu_in_parent: imu_frame.placement,
        },
        coupling_constraint: t.coupling_constraint.clone(),
        coupling_gain: e.coupling_gain,
        noise_sampling: e.noise_sampling,
        noise,
        geometry_tolerance,
    })
}

/// Validates and builds a parsed scenario; `path` names the file (model paths are relative
/// to its directory), `text` is its TOML text, `seed` (if given) replaces the base seed.
pub fn compile(
    mut file: ScenarioFile,
    path: &Path,
    text: &str,
    seed: Option<u64>,
) -> Result<RunDescription, ScenarioError> {
    let source = SourceText {
        name: path.display().to_string(),
        text: text.to_string(),
    };
    let ctx = Ctx {
        path,
        source: &source,
    };
    if let Some(s) = seed {
        file.seed = Some(s);
    }
    let base_seed = file.seed.unwrap_or(1);
    check_name(&ctx, "name", &file.name)?;
    let timing = timing(&ctx, &file)?;
    // models: the scenario's uncertain bodies stay bodies; the controller's model defaults
    // to the plant's file, with each block's nominal inertia applied.
    let entries: Vec<UncertainEntry> = file.blocks.iter().map(entry_of).collect();
    let mut warnings = Vec::new();
    let plant = load_model(
        &ctx,
        "models.plant",
        &file.models.plant,
        &entries,
        &mut warnings,
    )?;
    let controller_file = file
        .models
        .controller
        .as_deref()
        .unwrap_or(&file.models.plant);
    let mut controller_model = load_model(
        &ctx,
        "models.controller",
        controller_file,
        &entries,
        &mut warnings,
    )?;
    controller_model.model = nominal_model(
        &controller_model.model,
        &entries,
        &controller_model.path.display().to_string(),
    )
    .map_err(|e| ctx.model("blocks", e))?;
    let (pn, cn) = (
        plant.model.coordinate_names(),
        controller_model.model.coordinate_names(),
    );
    if pn != cn {
        return Err(ctx.invalid(
            "models.controller",
            format!(
                "the controller's model has the joints [{}], the plant [{}]; they must be the same, in the same order",
                cn.join(", "),
                pn.join(", ")
            ),
        ));
    }
    let controlled = controlled_of(&plant.model, &plant.closure);
    if controlled_of(&controller_model.model, &controller_model.closure) != controlled {
        return Err(ctx.invalid(
            "models.controller",
            "the controller's model must have the plant's closed-chain structure and independent coordinates ([reduction])",
        ));
    }
    let m = controlled.len();
    // plant
    let stabilisation = match &file.plant.stabilisation {
        Some(s) => Stabilisation {
            velocity_gain: ctx
                .non_negative("plant.stabilisation.velocity_gain", s.velocity_gain)?,
            position_gain: ctx
                .non_negative("plant.stabilisation.position_gain", s.position_gain)?,
        },
        None => Stabilisation::default(),
    };
    if plant.closure.is_none()
        && (file.plant.stabilisation.is_some()
            || file.plant.velocity_product != VelocityProductSpec::Exact)
    {
        return Err(ctx.invalid(
            "plant",
            "stabilisation and velocity_product apply to closed-chain plants only",
        ));
    }
    let settings = ConstrainedDynamicsSettings {
        stabilisation,
        velocity_product: match file.plant.velocity_product {
            VelocityProductSpec::Exact => VelocityProduct::Exact,
            VelocityProductSpec::Authors => VelocityProduct::Reference,
        },
    };
    let (motor_jacobian, motor_names) = motors(&ctx, &file.actuation, &plant.model)?;
    let user = user_torques(&ctx, &file, &plant.model)?;
    let initial = initial_state(&ctx, &file, &plant, &controlled)?;
    // signals
    let mut seeds = Vec::new();
    let (reference, s) = signal(&ctx, "reference", &file.reference, m, base_seed)?;
    seeds.push(("reference".to_string(), s));
    let disturbance = match &file.disturbance {
        Some(d) => {
            let (sig, s) = signal(&ctx, "disturbance", d, motor_jacobian.nrows(), base_seed)?;
            seeds.push(("disturbance".to_string(), s));
            Some(sig)
        }
        None => None,
    };
    let user_torque = match &file.user_torque {
        Some(d) => {
            if user.is_empty() {
                return Err(ctx.invalid(
                    "user_torque",
                    "needs [[user_torques]] entries (one per row of the signal)",
                ));
            }
            let (sig, s) = signal(&ctx, "user_torque", d, user.len(), base_seed)?;
            seeds.push(("user_torque".to_string(), s));
            Some(sig)
        }
        None => None,
    };
    // controller
    let compiled = blocks(&ctx, &file, &controller_model.model, &plant.model)?;
    let np = compiled.p_hat0.len();
    let gamma_inv = gamma_inverse(&ctx, &file, &compiled, np)?;
    let c = &file.controller;
    let square = |key: &str, spec: &MatrixSpec| ctx.matrix(key, spec, m, m);
    let coriolis = match c.factorisation {
        FactorisationSpec::Reference => {
            if plant.closure.is_some() {
                return Err(ctx.invalid(
                    "controller.factorisation",
                    "the authors' form (\"reference\") is implemented for tree models only; use \"christoffel\" or \"body_jacobian\"",
                ));
            }
            CoriolisForm::Reference {
                fd_step: ctx.positive("controller.fd_step", c.fd_step.unwrap_or(timing.step))?,
            }
        }
        other => {
            if c.fd_step.is_some() {
                return Err(ctx.invalid(
                    "controller.fd_step",
                    "only allowed with factorisation = \"reference\"",
                ));
            }
            CoriolisForm::Exact(if other == FactorisationSpec::BodyJacobian {
                Factorisation::BodyJacobian
            } else {
                Factorisation::Christoffel
            })
        }
    };
    let jw = match &c.jw {
        JwSpec::InputJacobianTimes {
            input_jacobian_times,
        } => JwRule::InputJacobianTimes(ctx.finite("controller.jw", *input_jacobian_times)?),
        JwSpec::Matrix(spec) => {
            let mat = spec
                .to_matrix(m)
                .map_err(|e| ctx.invalid("controller.jw", e))?;
            JwRule::Matrix(mat)
        }
    };
    let gains = Gains {
        k1: square("controller.k1", &c.k1)?,
        k2: square("controller.k2", &c.k2)?,
        k3: square("controller.k3", &c.k3)?,
        c1: ctx.finite("controller.c1", c.c1)?,
        c2: ctx.finite("controller.c2", c.c2.unwrap_or(2.0))?,
        jw: DMatrix::zeros(0, 0),
        gamma_inv,
    };
    let damping_velocity = match c.damping_velocity {
        super::file::DampingVelocitySpec::Controller => DampingVelocity::Reduced,
        super::file::DampingVelocitySpec::Measured => {
            if plant.closure.is_none() {
                return Err(ctx.invalid(
                    "controller.damping_velocity",
                    "only allowed for closed-chain models (a tree controller measures every velocity)",
                ));
            }
            DampingVelocity::External
        }
    };
    let mut variant_list = variants(&ctx, &file, m)?;
    let configs =
        super::safety::adaptation_configs(&ctx, &file, &compiled.blocks, variant_list.len())?;
    for (variant, config) in variant_list.iter_mut().zip(configs) {
        variant.adaptation = config;
    }
    let supervisor = match &file.supervisor {
        Some(section) => Some(super::safety::supervisor(
            &ctx,
            section,
            &controller_model.model,
            &motor_jacobian,
            &motor_names,
            &controlled,
        )?),
        None => None,
    };
    let controlled_names: Vec<String> = controlled.iter().map(|&c| pn[c].clone()).collect();
    let sensor_faults = super::safety::sensor_faults(
        &ctx,
        &file,
        &controlled_names,
        timing.time_of(timing.samples),
    )?;
    let estimator_description = match &file.estimator {
        Some(e) => Some(estimator(&ctx, e, &plant, &controller_model, base_seed)?),
        None => None,
    };
    let warmup = match &file.warmup {
        Some(w) => {
            if estimator_description.is_none() {
                return Err(ctx.invalid(
                    "warmup",
                    "a warm-up runs the estimator alone; it needs an [estimator]",
                ));
            }
            if w.driver != "computed_torque_user" {
                return Err(ctx.invalid(
                    "warmup.driver",
                    format!(
                        "'{}' is not a warm-up driver; allowed: computed_torque_user",
                        w.driver
                    ),
                ));
            }
            if user.len() != m {
                return Err(ctx.invalid(
                    "warmup.driver",
                    format!(
                        "the computed-torque user needs one user torque per controlled coordinate ({m}); the scenario has {}",
                        user.len()
                    ),
                ));
            }
            let d = ctx.non_negative("warmup.duration_s", w.duration_s)?;
            let steps = (d * timing.sim_rate_hz).round();
            if steps > MAX_STEPS {
                return Err(ctx.invalid(
                    "warmup.duration_s",
                    format!("{d} s gives {steps} steps; allowed at most 1e9"),
                ));
            }
            Some(WarmupDescription {
                samples: steps as usize + 1,
                noise_time_offset_s: ctx.non_negative(
                    "warmup.noise_time_offset_s",
                    w.noise_time_offset_s.unwrap_or(0.0),
                )?,
            })
        }
        None => None,
    };
    // outputs and metrics
    if file.output.csv_stride == 0 {
        return Err(ctx.invalid("output.csv_stride", "must be >= 1"));
    }
    let every_s = ctx.non_negative("output.regressor_every_s", file.output.regressor_every_s)?;
    let snapshot_every = if every_s > 0.0 {
        ((every_s / timing.control_period()).round() as usize).max(1)
    } else {
        0
    };
    let metrics = metric_settings(&ctx, &file, &timing)?;
    let parameter_names: Vec<String> = compiled
        .blocks
        .iter()
        .flat_map(|b| b.parameter_names(&controller_model.model))
        .collect();
    let description = RunDescription {
        path: path.to_path_buf(),
        source: source.clone(),
        seed: base_seed,
        timing,
        plant: PlantDescription {
            source: plant.path,
            model: plant.model,
            closure: plant.closure,
            settings,
            motor_jacobian,
            motor_names,
            user_torques: user,
            initial_state: initial,
        },
        controller: ControllerDescription {
            source: controller_model.path,
            model: controller_model.model,
            model_file: controller_model.file,
            closure: controller_model.closure,
            blocks: compiled.blocks,
            coriolis,
            gains,
            jw,
            variants: variant_list,
            parameter_names,
            p_true: compiled.p_true,
            p_hat0: compiled.p_hat0,
            adapt: compiled.adapt,
            controlled,
            damping_velocity,
            supervisor,
        },
        signals: Signals {
            reference,
            disturbance,
            user_torque,
            seeds,
        },
        estimator: estimator_description,
        warmup,
        output: OutputSettings {
            csv_stride: file.output.csv_stride,
            snapshot_every,
        },
        metrics,
        sensor_faults,
        warnings,
        file,
    };
    // Every variant's controller is built once now, so that gains, blocks and the model
    // are checked before the run.
    for (k, _) in description.controller.variants.iter().enumerate() {
        crate::control_stage::ControlStage::new(&description, k, None).map_err(|e| {
            let key = if matches!(e, ControlError::Gain { .. }) {
                "controller".to_string()
            } else if file_has_feedback(&description.file) {
                format!("feedback[{k}]")
            } else {
                "controller".to_string()
            };
            ctx.control(&key, e)
        })?;
    }
    Ok(description)
}

fn file_has_feedback(file: &ScenarioFile) -> bool {
    !file.feedback.is_empty()
}

fn metric_settings(
    ctx: &Ctx,
    file: &ScenarioFile,
    timing: &Timing,
) -> Result<MetricSettings, ScenarioError> {
    let end = timing.time_of(timing.samples);
    let m = &file.metrics;
    let windows = match &m.windows {
        Some(w) => {
            for (k, [a, b]) in w.iter().enumerate() {
                let key = format!("metrics.windows[{k}]");
                if !(a.is_finite() && b.is_finite() && *a >= 0.0 && a < b && *b <= end + 1e-9) {
                    return Err(ctx.invalid(
                        &key,
                        format!("[{a}, {b}] must satisfy 0 <= start < end <= {end} s (the run)"),
                    ));
                }
            }
            w.clone()
        }
        None => vec![[0.0, end]],
    };
    let sample_times_s = match &m.sample_times_s {
        Some(times) => {
            for (k, t) in times.iter().enumerate() {
                if !(t.is_finite() && *t >= 0.0 && *t <= end + 1e-9) {
                    return Err(ctx.invalid(
                        &format!("metrics.sample_times_s[{k}]"),
                        format!("{t} s must lie in the run [0, {end}] s"),
                    ));
                }
            }
            times.clone()
        }
        None => vec![end],
    };
    let chatter_cutoff_hz = match m.chatter_cutoff_hz {
        Some(f) => {
            let nyquist = timing.control_rate_hz / 2.0;
            if !(f.is_finite() && f > 0.0 && f < nyquist) {
                return Err(ctx.invalid(
                    "metrics.chatter_cutoff_hz",
                    format!("{f} Hz must lie in (0, {nyquist}) Hz (half the control rate)"),
                ));
            }
            Some(f)
        }
        None => None,
    };
    Ok(MetricSettings {
        windows,
        sample_times_s,
        chatter_cutoff_hz,
    })
}
