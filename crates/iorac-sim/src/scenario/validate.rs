//! Load-time checks of a scenario's values: every number finite, of the right sign, inside
//! its range and consistent with the other keys (rates and the run's span, windows and
//! snapshot periods inside the run, frequencies below the Nyquist frequency of the rate
//! they are sampled at), and every count that sizes an allocation or a loop bounded, before
//! anything is built. [`validate`] reads the parsed file alone (it runs first, so that no
//! size is used before it is checked); [`tetrahedra`] checks the load tetrahedra of the
//! paper bodies on the controller's model once it is built. Errors name the file, the line
//! and the key, and say what is allowed.

// `ScenarioError` is returned once per scenario load (never in a loop).
#![allow(clippy::result_large_err)]

use iorac_control::ParameterBlock;
use iorac_dynamics::input::number;
use iorac_dynamics::{forward_kinematics, frame_pose, Data, Model};
use nalgebra::Vector3;

use super::description::RunDescription;
use super::error::ScenarioError;
use super::file::{
    AdaptationSection, AmplitudeSpec, BlockSetSection, BoxSpec, JwSpec, LeakageSpec,
    MassRegionSpec, PerMotor, PriorSpec, ScenarioFile, SignalSection, SupervisorSection,
};
use super::location::SourceText;
use super::matrix::MatrixSpec;
use crate::signals::{FrequencyConfig, MAX_FREQUENCIES, MAX_SIGNAL_ROWS, MAX_SKIPPED_DRAWS};

/// Most plant steps of a run, and of a warm-up: 1e8 (55 h at 500 Hz; the paper's longest run
/// has 3e5). Larger runs take hours per variant and are typing errors more often than not.
pub const MAX_STEPS: f64 = 1e8;

/// Highest plant rate (Hz): a 10 µs step, ten times the fastest exoskeleton loops (10 kHz).
pub const MAX_RATE_HZ: f64 = 1e5;

/// Longest time in a scenario (s): durations, offsets (about 116 days; `t + offset` keeps a
/// resolution of 2 ns).
pub const MAX_TIME_S: f64 = 1e7;

/// Largest magnitude of any other number of a scenario (states, signal amplitudes, scales
/// and offsets, gains, parameters, covariances): 1e12. Larger values are typing errors, and
/// their products with each other overflow.
pub const MAX_MAGNITUDE: f64 = 1e12;

/// Most entries of a list that sizes work: windows, sample times, blocks, feedback
/// variants, user torques, noise signals.
pub const MAX_LIST_ENTRIES: usize = 1000;

/// Most `J_p` snapshots of a run (`duration_s / output.regressor_every_s`).
pub const MAX_SNAPSHOTS: f64 = 1e5;

/// A load tetrahedron is degenerate when `|det [x2 - x1, x3 - x1, x4 - x1]|` is below this
/// times the cube of its longest edge (a regular tetrahedron has 0.71): four coincident,
/// collinear or coplanar vertices make the paper body's centre-of-mass parameterisation
/// (paper Eq. 21) singular.
pub const DEGENERATE_TETRAHEDRON: f64 = 1e-9;

/// Allowed forward-difference step of `factorisation = "reference"` (s).
pub const FD_STEP_RANGE_S: [f64; 2] = [1e-9, 0.1];

/// The checks' access to the file's text, for locations.
struct Check<'a> {
    source: &'a SourceText,
}

impl Check<'_> {
    fn invalid(&self, key: &str, message: impl Into<String>) -> ScenarioError {
        ScenarioError::Invalid {
            location: self.source.location(key),
            key: key.to_string(),
            message: message.into(),
        }
    }

    /// `v` is finite and at most [`MAX_MAGNITUDE`] in magnitude.
    fn finite(&self, key: &str, v: f64) -> Result<(), ScenarioError> {
        if v.is_finite() && v.abs() <= MAX_MAGNITUDE {
            Ok(())
        } else {
            Err(self.invalid(
                key,
                format!(
                    "{} must be a finite number of magnitude at most 1e12",
                    number(v)
                ),
            ))
        }
    }

    /// `low <= v <= high` (or `low < v` with `open_low`), `v` finite.
    fn within(
        &self,
        key: &str,
        v: f64,
        low: f64,
        open_low: bool,
        high: f64,
        unit: &str,
    ) -> Result<(), ScenarioError> {
        let above = if open_low { v > low } else { v >= low };
        if v.is_finite() && above && v <= high {
            return Ok(());
        }
        let bracket = if open_low { "(" } else { "[" };
        Err(self.invalid(
            key,
            format!(
                "{}{unit} must lie in {bracket}{}, {}]{unit}",
                number(v),
                number(low),
                number(high)
            ),
        ))
    }

    fn positive(&self, key: &str, v: f64) -> Result<(), ScenarioError> {
        self.within(key, v, 0.0, true, MAX_MAGNITUDE, "")
    }

    fn non_negative(&self, key: &str, v: f64) -> Result<(), ScenarioError> {
        self.within(key, v, 0.0, false, MAX_MAGNITUDE, "")
    }

    fn finite_list(&self, key: &str, values: &[f64]) -> Result<(), ScenarioError> {
        for (i, v) in values.iter().enumerate() {
            self.finite(&format!("{key}[{i}]"), *v)?;
        }
        Ok(())
    }

    fn matrix(&self, key: &str, spec: &MatrixSpec) -> Result<(), ScenarioError> {
        match spec {
            MatrixSpec::Scalar(s) => self.finite(key, *s),
            MatrixSpec::Diagonal(d) => self.finite_list(key, d),
            MatrixSpec::Full(rows) => {
                for (i, row) in rows.iter().enumerate() {
                    self.finite_list(&format!("{key}[{i}]"), row)?;
                }
                Ok(())
            }
        }
    }

    fn count(&self, key: &str, count: usize, limit: usize) -> Result<(), ScenarioError> {
        if count <= limit {
            Ok(())
        } else {
            Err(self.invalid(
                key,
                format!("has {count} entries; at most {limit} are accepted"),
            ))
        }
    }
}

/// Checks the values of a parsed scenario that do not need its models (module doc).
pub fn validate(file: &ScenarioFile, source: &SourceText) -> Result<(), ScenarioError> {
    let c = Check { source };
    let run = timing(&c, file)?;
    if let Some(q) = &file.initial.q {
        c.finite_list("initial.q", q)?;
    }
    if let Some(qdot) = &file.initial.qdot {
        c.finite_list("initial.qdot", qdot)?;
    }
    if let Some(s) = &file.plant.stabilisation {
        c.non_negative("plant.stabilisation.velocity_gain", s.velocity_gain)?;
        c.non_negative("plant.stabilisation.position_gain", s.position_gain)?;
    }
    if let Some(j) = &file.actuation.input_jacobian {
        c.matrix("actuation.input_jacobian", j)?;
    }
    c.count("user_torques", file.user_torques.len(), MAX_LIST_ENTRIES)?;
    for (k, u) in file.user_torques.iter().enumerate() {
        c.finite_list(&format!("user_torques[{k}].axis"), &u.axis)?;
    }
    blocks(&c, file, &run)?;
    controller(&c, file)?;
    signal(
        &c,
        "reference",
        &file.reference,
        run.sim_nyquist(),
        "half the sim rate",
    )?;
    for (key, s) in [
        ("disturbance", &file.disturbance),
        ("user_torque", &file.user_torque),
    ] {
        if let Some(s) = s {
            signal(&c, key, s, run.sim_nyquist(), "half the sim rate")?;
        }
    }
    if let Some(e) = &file.estimator {
        if let Some(t) = e.geometry_tolerance {
            c.positive("estimator.geometry_tolerance", t)?;
        }
        let cv = &e.covariances;
        for (name, m) in [
            ("p0", &cv.p0),
            ("q", &cv.q),
            ("r", &cv.r),
            ("q_base", &cv.q_base),
            ("r_base", &cv.r_base),
        ] {
            if let Some(m) = m {
                c.matrix(&format!("estimator.covariances.{name}"), m)?;
            }
        }
        c.count("estimator.noise", e.noise.len(), MAX_LIST_ENTRIES)?;
        for (k, s) in e.noise.iter().enumerate() {
            // the filter reads its measurement noise at the control instants
            let nyquist = run.control_rate_hz / 2.0;
            signal(
                &c,
                &format!("estimator.noise[{k}]"),
                s,
                nyquist,
                "half the control rate",
            )?;
        }
    }
    if let Some(w) = &file.warmup {
        c.within(
            "warmup.duration_s",
            w.duration_s,
            0.0,
            false,
            MAX_TIME_S,
            " s",
        )?;
        let steps = (w.duration_s * run.sim_rate_hz).round();
        if steps > MAX_STEPS {
            return Err(c.invalid(
                "warmup.duration_s",
                format!(
                    "{} s at {} Hz gives {} plant steps; at most 1e8 are accepted",
                    number(w.duration_s),
                    number(run.sim_rate_hz),
                    number(steps)
                ),
            ));
        }
        if let Some(offset) = w.noise_time_offset_s {
            c.within(
                "warmup.noise_time_offset_s",
                offset,
                0.0,
                false,
                MAX_TIME_S,
                " s",
            )?;
        }
    }
    output(&c, file, &run)?;
    metrics(&c, file, &run)?;
    adaptation(&c, file)?;
    if let Some(s) = &file.supervisor {
        supervisor(&c, s)?;
    }
    sensor_faults(&c, file, &run)
}

/// A box's bounds: finite numbers (their count and order are checked when the set is
/// built).
fn box_bounds(c: &Check, key: &str, b: &BoxSpec) -> Result<(), ScenarioError> {
    for (name, v) in [("lower", &b.lower), ("upper", &b.upper)] {
        c.finite_list(&format!("{key}.{name}"), v)?;
    }
    Ok(())
}

/// `[blocks.set]`: bounds finite, masses and semi-axes of the right sign.
fn block_set(c: &Check, key: &str, set: &BlockSetSection) -> Result<(), ScenarioError> {
    if let Some(m) = set.minimum_mass {
        c.non_negative(&format!("{key}.minimum_mass"), m)?;
    }
    if let Some(b) = &set.centre_of_mass {
        box_bounds(c, &format!("{key}.centre_of_mass"), b)?;
    }
    match &set.mass_region {
        Some(MassRegionSpec::Box(b)) => box_bounds(c, &format!("{key}.mass_region.box"), b)?,
        Some(MassRegionSpec::Ellipsoid(e)) => {
            let k = format!("{key}.mass_region.ellipsoid");
            c.finite_list(&format!("{k}.centre"), &e.centre)?;
            for (i, a) in e.semi_axes.iter().enumerate() {
                c.positive(&format!("{k}.semi_axes[{i}]"), *a)?;
            }
        }
        None => {}
    }
    for (name, v) in [
        ("maximum", &set.maximum),
        ("lower", &set.lower),
        ("upper", &set.upper),
    ] {
        if let Some(v) = v {
            c.finite_list(&format!("{key}.{name}"), v)?;
        }
    }
    if let Some(v) = &set.maximum {
        for (i, d) in v.iter().enumerate() {
            c.non_negative(&format!("{key}.maximum[{i}]"), *d)?;
        }
    }
    Ok(())
}

/// `[controller.adaptation]` or a variant's `adaptation`: rates and widths > 0, a prior of
/// finite values.
fn adaptation_section(c: &Check, key: &str, a: &AdaptationSection) -> Result<(), ScenarioError> {
    match a.leakage {
        Some(LeakageSpec::Sigma { sigma }) => c.positive(&format!("{key}.leakage.sigma"), sigma)?,
        Some(LeakageSpec::E { nu }) => c.positive(&format!("{key}.leakage.nu"), nu)?,
        Some(LeakageSpec::None) | None => {}
    }
    if let Some(PriorSpec::Values(v)) = &a.prior {
        c.finite_list(&format!("{key}.prior"), v)?;
    }
    if let Some(d) = a.dead_zone {
        c.positive(&format!("{key}.dead_zone"), d)?;
    }
    Ok(())
}

/// The adaptation options of the blocks, the controller and the variants.
fn adaptation(c: &Check, file: &ScenarioFile) -> Result<(), ScenarioError> {
    for (k, b) in file.blocks.iter().enumerate() {
        if let Some(g) = b.natural_gain {
            c.positive(&format!("blocks[{k}].natural_gain"), g)?;
        }
        if let Some(set) = &b.set {
            block_set(c, &format!("blocks[{k}].set"), set)?;
        }
    }
    if let Some(a) = &file.controller.adaptation {
        adaptation_section(c, "controller.adaptation", a)?;
    }
    for (k, f) in file.feedback.iter().enumerate() {
        if let Some(a) = &f.adaptation {
            adaptation_section(c, &format!("feedback[{k}].adaptation"), a)?;
        }
    }
    Ok(())
}

/// A per-motor value: one number or a list, each > 0 (`positive`) or >= 0, at most
/// [`MAX_MAGNITUDE`].
fn per_motor(
    c: &Check,
    key: &str,
    value: &Option<PerMotor>,
    positive: bool,
) -> Result<(), ScenarioError> {
    let check = |key: &str, x: f64| {
        if positive {
            c.positive(key, x)
        } else {
            c.non_negative(key, x)
        }
    };
    match value {
        None => Ok(()),
        Some(PerMotor::All(x)) => check(key, *x),
        Some(PerMotor::Each(v)) => {
            c.count(key, v.len(), MAX_LIST_ENTRIES)?;
            for (i, x) in v.iter().enumerate() {
                check(&format!("{key}[{i}]"), *x)?;
            }
            Ok(())
        }
    }
}

/// `[supervisor]`: limits and gains > 0, damping, stiffness and margins >= 0, joint ranges
/// finite with lower < upper, the watchdog's age inside [`MAX_TIME_S`].
fn supervisor(c: &Check, s: &SupervisorSection) -> Result<(), ScenarioError> {
    if let Some(m) = s.soft_margin {
        c.non_negative("supervisor.soft_margin", m)?;
    }
    for (name, value, positive) in [
        ("torque_limit", &s.torque_limit, true),
        ("torque_rate_limit", &s.torque_rate_limit, true),
        ("velocity_limit", &s.velocity_limit, true),
        ("position_gain", &s.position_gain, true),
        ("velocity_gain", &s.velocity_gain, true),
        ("brake_damping", &s.brake_damping, false),
        ("hold_stiffness", &s.hold_stiffness, false),
    ] {
        per_motor(c, &format!("supervisor.{name}"), value, positive)?;
    }
    if let Some(a) = s.max_measurement_age_s {
        c.within(
            "supervisor.max_measurement_age_s",
            a,
            0.0,
            true,
            MAX_TIME_S,
            " s",
        )?;
    }
    if let Some(r) = s.max_constraint_residual {
        c.positive("supervisor.max_constraint_residual", r)?;
    }
    c.count("supervisor.joints", s.joints.len(), MAX_LIST_ENTRIES)?;
    for (k, j) in s.joints.iter().enumerate() {
        let key = format!("supervisor.joints[{k}]");
        for (name, v) in [
            ("torque_limit", j.torque_limit),
            ("torque_rate_limit", j.torque_rate_limit),
            ("velocity_limit", j.velocity_limit),
        ] {
            if let Some(v) = v {
                c.positive(&format!("{key}.{name}"), v)?;
            }
        }
        for (name, v) in [("lower", j.lower), ("upper", j.upper)] {
            if let Some(v) = v {
                c.finite(&format!("{key}.{name}"), v)?;
            }
        }
        if let (Some(l), Some(u)) = (j.lower, j.upper) {
            if l >= u {
                return Err(c.invalid(
                    &format!("{key}.upper"),
                    format!(
                        "{} must be above lower = {} (the joint range is [lower, upper])",
                        number(u),
                        number(l)
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// `[[sensor_faults]]`: each window `0 <= start_s < end_s <= ` the end of the run.
fn sensor_faults(c: &Check, file: &ScenarioFile, run: &Run) -> Result<(), ScenarioError> {
    c.count("sensor_faults", file.sensor_faults.len(), MAX_LIST_ENTRIES)?;
    let end = run.end_s();
    for (k, f) in file.sensor_faults.iter().enumerate() {
        let key = format!("sensor_faults[{k}]");
        let (a, b) = (f.start_s, f.end_s);
        if !(a.is_finite() && a >= 0.0 && a < end) {
            return Err(c.invalid(
                &format!("{key}.start_s"),
                format!("{} s must lie in the run [0, {}) s", number(a), number(end)),
            ));
        }
        if !(b.is_finite() && b > a && b <= end + 1e-9) {
            return Err(c.invalid(
                &format!("{key}.end_s"),
                format!(
                    "{} s must lie in ({}, {}] s: after start_s and inside the run",
                    number(b),
                    number(a),
                    number(end)
                ),
            ));
        }
    }
    Ok(())
}

/// The generic figures of merit: windows and sample times inside the run, the chattering
/// cutoff below half the control rate.
fn metrics(c: &Check, file: &ScenarioFile, run: &Run) -> Result<(), ScenarioError> {
    let m = &file.metrics;
    let end = run.end_s();
    if let Some(w) = &m.windows {
        c.count("metrics.windows", w.len(), MAX_LIST_ENTRIES)?;
        for (k, &[a, b]) in w.iter().enumerate() {
            if !(a.is_finite() && b.is_finite() && a >= 0.0 && a < b && b <= end + 1e-9) {
                return Err(c.invalid(
                    &format!("metrics.windows[{k}]"),
                    format!(
                        "[{}, {}] must satisfy 0 <= start < end <= {} s (the run)",
                        number(a),
                        number(b),
                        number(end)
                    ),
                ));
            }
        }
    }
    if let Some(times) = &m.sample_times_s {
        c.count("metrics.sample_times_s", times.len(), MAX_LIST_ENTRIES)?;
        for (k, &t) in times.iter().enumerate() {
            if !(t.is_finite() && t >= 0.0 && t <= end + 1e-9) {
                return Err(c.invalid(
                    &format!("metrics.sample_times_s[{k}]"),
                    format!("{} s must lie in the run [0, {}] s", number(t), number(end)),
                ));
            }
        }
    }
    if let Some(f) = m.chatter_cutoff_hz {
        let nyquist = run.control_rate_hz / 2.0;
        if !(f.is_finite() && f > 0.0 && f < nyquist) {
            return Err(c.invalid(
                "metrics.chatter_cutoff_hz",
                format!(
                    "{} Hz must lie in (0, {}) Hz (half the control rate)",
                    number(f),
                    number(nyquist)
                ),
            ));
        }
    }
    Ok(())
}

/// The checked rates and span of a run.
struct Run {
    sim_rate_hz: f64,
    control_rate_hz: f64,
    duration_s: f64,
    /// Plant steps, `round(duration_s * sim_rate_hz)`.
    steps: f64,
}

impl Run {
    fn sim_nyquist(&self) -> f64 {
        self.sim_rate_hz / 2.0
    }
    /// The time of the last sample (s), as the compiled timing gives it.
    fn end_s(&self) -> f64 {
        self.steps / self.sim_rate_hz
    }
}

fn timing(c: &Check, file: &ScenarioFile) -> Result<Run, ScenarioError> {
    let t = &file.timing;
    c.within(
        "timing.sim_rate_hz",
        t.sim_rate_hz,
        0.0,
        true,
        MAX_RATE_HZ,
        " Hz",
    )?;
    c.within(
        "timing.control_rate_hz",
        t.control_rate_hz,
        0.0,
        true,
        t.sim_rate_hz,
        " Hz",
    )?;
    c.within(
        "timing.duration_s",
        t.duration_s,
        0.0,
        true,
        MAX_TIME_S,
        " s",
    )?;
    let steps = (t.duration_s * t.sim_rate_hz).round();
    if !(1.0..=MAX_STEPS).contains(&steps) {
        return Err(c.invalid(
            "timing.duration_s",
            format!(
                "{} s at {} Hz gives {} plant steps; 1 to 1e8 are accepted",
                number(t.duration_s),
                number(t.sim_rate_hz),
                number(steps)
            ),
        ));
    }
    if t.duration_s * t.control_rate_hz < 1.0 - 1e-9 {
        return Err(c.invalid(
            "timing.control_rate_hz",
            format!(
                "{} Hz does not run the controller once in the run ({} s); the control \
                 period must be at most duration_s",
                number(t.control_rate_hz),
                number(t.duration_s)
            ),
        ));
    }
    Ok(Run {
        sim_rate_hz: t.sim_rate_hz,
        control_rate_hz: t.control_rate_hz,
        duration_s: t.duration_s,
        steps,
    })
}

/// A frequency list: 1 to [`MAX_FREQUENCIES`] entries, each in `[0, nyquist)` Hz (`(0,
/// nyquist)` with `positive`).
fn frequencies(
    c: &Check,
    key: &str,
    f: &FrequencyConfig,
    positive: bool,
    nyquist: f64,
    nyquist_name: &str,
) -> Result<(), ScenarioError> {
    let count = f.count();
    if count == 0 || count > MAX_FREQUENCIES {
        let key = match f {
            FrequencyConfig::Linspace { .. } => format!("{key}.n"),
            FrequencyConfig::List { .. } => format!("{key}.hz"),
        };
        return Err(c.invalid(
            &key,
            format!("gives {count} frequencies; 1 to {MAX_FREQUENCIES} are accepted"),
        ));
    }
    let values: Vec<(String, f64)> = match f {
        FrequencyConfig::Linspace { lo_hz, hi_hz, .. } => vec![
            (format!("{key}.lo_hz"), *lo_hz),
            (format!("{key}.hi_hz"), *hi_hz),
        ],
        FrequencyConfig::List { hz } => hz
            .iter()
            .enumerate()
            .map(|(i, x)| (format!("{key}.hz[{i}]"), *x))
            .collect(),
    };
    for (key, x) in values {
        let above = if positive { x > 0.0 } else { x >= 0.0 };
        if !(x.is_finite() && above && x < nyquist) {
            let low = if positive { "(0" } else { "[0" };
            return Err(c.invalid(
                &key,
                format!(
                    "{} Hz must lie in {low}, {}) Hz ({nyquist_name}: a higher frequency \
                     aliases)",
                    number(x),
                    number(nyquist)
                ),
            ));
        }
    }
    Ok(())
}

/// A signal section: its frequencies below `nyquist`, its counts, amplitudes, scale and
/// offset.
fn signal(
    c: &Check,
    key: &str,
    s: &SignalSection,
    nyquist: f64,
    nyquist_name: &str,
) -> Result<(), ScenarioError> {
    frequencies(
        c,
        &format!("{key}.frequencies"),
        &s.frequencies,
        false,
        nyquist,
        nyquist_name,
    )?;
    let amplitudes = format!("{key}.amplitudes");
    let dims = |dims: &Option<usize>| match dims {
        Some(d) if *d > MAX_SIGNAL_ROWS => Err(c.invalid(
            &format!("{amplitudes}.dims"),
            format!("is {d}; a signal has at most {MAX_SIGNAL_ROWS} rows"),
        )),
        _ => Ok(()),
    };
    match &s.amplitudes {
        AmplitudeSpec::Seeded { base, dims: d, .. } => {
            c.non_negative(&format!("{amplitudes}.base"), *base)?;
            dims(d)?;
        }
        AmplitudeSpec::MatlabStream {
            base,
            dims: d,
            skip,
        } => {
            c.non_negative(&format!("{amplitudes}.base"), *base)?;
            dims(d)?;
            if *skip > MAX_SKIPPED_DRAWS {
                return Err(c.invalid(
                    &format!("{amplitudes}.skip"),
                    format!("is {skip}; at most 1e8 draws are skipped"),
                ));
            }
        }
        AmplitudeSpec::Explicit { sine, cosine } => {
            let m = s.frequencies.count();
            for (name, rows) in [("sine", sine), ("cosine", cosine)] {
                let key = format!("{amplitudes}.{name}");
                if rows.len() > MAX_SIGNAL_ROWS {
                    return Err(c.invalid(
                        &key,
                        format!(
                            "has {} rows; a signal has at most {MAX_SIGNAL_ROWS}",
                            rows.len()
                        ),
                    ));
                }
                for (j, row) in rows.iter().enumerate() {
                    if row.len() != m {
                        return Err(c.invalid(
                            &format!("{key}[{j}]"),
                            format!(
                                "has {} entries; expected {m} (one per frequency)",
                                row.len()
                            ),
                        ));
                    }
                    c.finite_list(&format!("{key}[{j}]"), row)?;
                }
            }
        }
    }
    for (name, v) in [("scale", &s.scale), ("offset", &s.offset)] {
        if let Some(v) = v {
            c.count(&format!("{key}.{name}"), v.len(), MAX_SIGNAL_ROWS)?;
            c.finite_list(&format!("{key}.{name}"), v)?;
        }
    }
    Ok(())
}

fn blocks(c: &Check, file: &ScenarioFile, run: &Run) -> Result<(), ScenarioError> {
    c.count("blocks", file.blocks.len(), MAX_LIST_ENTRIES)?;
    for (k, b) in file.blocks.iter().enumerate() {
        let key = format!("blocks[{k}]");
        if let Some(f) = &b.frequencies {
            // the BMFLC regressor is evaluated at the control instants
            frequencies(
                c,
                &format!("{key}.frequencies"),
                f,
                true,
                run.control_rate_hz / 2.0,
                "half the control rate",
            )?;
        }
        for (name, v) in [("p_true", &b.p_true), ("p_hat0", &b.p_hat0)] {
            if let Some(v) = v {
                c.finite_list(&format!("{key}.{name}"), v)?;
            }
        }
        if let Some(g) = &b.gamma_inv {
            c.matrix(&format!("{key}.gamma_inv"), g)?;
        }
    }
    Ok(())
}

fn controller(c: &Check, file: &ScenarioFile) -> Result<(), ScenarioError> {
    let s = &file.controller;
    if let Some(h) = s.fd_step {
        let [lo, hi] = FD_STEP_RANGE_S;
        c.within("controller.fd_step", h, lo, false, hi, " s")?;
    }
    for (name, m) in [("k1", &s.k1), ("k2", &s.k2), ("k3", &s.k3)] {
        c.matrix(&format!("controller.{name}"), m)?;
    }
    if let Some(g) = &s.gamma_inv {
        c.matrix("controller.gamma_inv", g)?;
    }
    c.finite("controller.c1", s.c1)?;
    if let Some(c2) = s.c2 {
        c.finite("controller.c2", c2)?;
    }
    match &s.jw {
        JwSpec::InputJacobianTimes {
            input_jacobian_times,
        } => {
            let v = *input_jacobian_times;
            if !(v.is_finite() && v > 0.0 && v <= MAX_MAGNITUDE) {
                return Err(c.invalid(
                    "controller.jw.input_jacobian_times",
                    format!(
                        "{} must lie in (0, 1e12] (J_w = s J_u; for J_w = 0 write jw = 0.0)",
                        number(v)
                    ),
                ));
            }
        }
        JwSpec::Matrix(m) => c.matrix("controller.jw", m)?,
    }
    c.count("feedback", file.feedback.len(), MAX_LIST_ENTRIES)?;
    for (k, f) in file.feedback.iter().enumerate() {
        if let Some(g) = &f.switching_gain {
            for (i, x) in g.iter().enumerate() {
                c.within(
                    &format!("feedback[{k}].switching_gain[{i}]"),
                    *x,
                    0.0,
                    false,
                    MAX_MAGNITUDE,
                    "",
                )?;
            }
        }
        if let Some(s) = f.sharpness {
            c.positive(&format!("feedback[{k}].sharpness"), s)?;
        }
    }
    Ok(())
}

fn output(c: &Check, file: &ScenarioFile, run: &Run) -> Result<(), ScenarioError> {
    let o = &file.output;
    if o.csv_stride == 0 {
        return Err(c.invalid(
            "output.csv_stride",
            "is 0; give a whole number >= 1 (1 writes every sample)",
        ));
    }
    let every = o.regressor_every_s;
    c.within(
        "output.regressor_every_s",
        every,
        0.0,
        false,
        MAX_TIME_S,
        " s",
    )?;
    if every == 0.0 {
        return Ok(());
    }
    let period = 1.0 / run.control_rate_hz;
    if every < period * (1.0 - 1e-9) || every > run.duration_s {
        return Err(c.invalid(
            "output.regressor_every_s",
            format!(
                "{} s must be 0 (no snapshots) or lie in [{}, {}] s (the control period to the \
                 run's duration)",
                number(every),
                number(period),
                number(run.duration_s)
            ),
        ));
    }
    if run.duration_s / every > MAX_SNAPSHOTS {
        return Err(c.invalid(
            "output.regressor_every_s",
            format!(
                "{} s gives {} J_p snapshots over the run; at most 1e5 are kept (use a longer \
                 period)",
                number(every),
                number((run.duration_s / every).floor())
            ),
        ));
    }
    Ok(())
}

/// The vertices of a paper body's load tetrahedron in its body's frame (m), at q = 0.
fn tetrahedron(model: &Model, body: usize, vertices: &[usize; 4]) -> Option<[Vector3<f64>; 4]> {
    let mut data = Data::new(model);
    forward_kinematics(model, &mut data, &vec![0.0; model.nq()]).ok()?;
    let pose = *data.body_pose(body)?;
    let mut x = [Vector3::zeros(); 4];
    for (j, &f) in vertices.iter().enumerate() {
        let p = frame_pose(model, &data, f).ok()?;
        x[j] = pose.rotation.transpose() * (p.translation - pose.translation);
    }
    Some(x)
}

/// `|det [x2 - x1, x3 - x1, x4 - x1]|` and the longest edge of a tetrahedron.
pub fn tetrahedron_volume_and_edge(x: &[Vector3<f64>; 4]) -> (f64, f64) {
    let det = (x[1] - x[0]).dot(&(x[2] - x[0]).cross(&(x[3] - x[0])));
    let mut edge: f64 = 0.0;
    for i in 0..4 {
        for j in i + 1..4 {
            edge = edge.max((x[j] - x[i]).norm());
        }
    }
    (det.abs(), edge)
}

/// Checks that the load tetrahedron of every paper body of a compiled scenario spans a
/// volume ([`DEGENERATE_TETRAHEDRON`]); the error names the block's `vertices` key.
pub fn tetrahedra(d: &RunDescription) -> Result<(), ScenarioError> {
    let c = Check { source: &d.source };
    let model = &d.controller.model;
    for (k, block) in d.controller.blocks.iter().enumerate() {
        let (ParameterBlock::PaperBody { body, vertices, .. }
        | ParameterBlock::PaperBodyFullInertia { body, vertices, .. }) = block
        else {
            continue;
        };
        let key = format!("blocks[{k}].vertices");
        let names = vertices
            .iter()
            .map(|&f| model.frames()[f].name.as_str())
            .collect::<Vec<_>>()
            .join(", ");
        let x = tetrahedron(model, *body, vertices).ok_or_else(|| {
            c.invalid(
                &key,
                format!("the positions of the vertex frames [{names}] cannot be computed"),
            )
        })?;
        let (det, edge) = tetrahedron_volume_and_edge(&x);
        if !(edge > 0.0 && det >= DEGENERATE_TETRAHEDRON * edge.powi(3)) {
            return Err(c.invalid(
                &key,
                format!(
                    "the load tetrahedron [{names}] is degenerate: its vertices are \
                     coincident, collinear or coplanar (|det| of its edges = {} m^3, longest \
                     edge {} m; at least 1e-9 x edge^3 is needed), so the paper body's \
                     centre-of-mass parameterisation (paper Eq. 21) is singular; place the \
                     four vertex frames so that they span a volume",
                    number(det),
                    number(edge)
                ),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_flat_tetrahedron_has_no_volume_relative_to_its_size() {
        let e = Vector3::new;
        let regular = [
            e(1.0, 1.0, 1.0),
            e(1.0, -1.0, -1.0),
            e(-1.0, 1.0, -1.0),
            e(-1.0, -1.0, 1.0),
        ];
        let (det, edge) = tetrahedron_volume_and_edge(&regular);
        assert!((edge - 8f64.sqrt()).abs() < 1e-15);
        assert!((det / edge.powi(3) - 1.0 / 2f64.sqrt()).abs() < 1e-12);
        // the same shape a million times smaller is as good
        let small = regular.map(|x| x * 1e-6);
        let (det_small, edge_small) = tetrahedron_volume_and_edge(&small);
        assert!(det_small >= DEGENERATE_TETRAHEDRON * edge_small.powi(3));
        let coplanar = [
            e(0.0, 0.0, 0.0),
            e(1.0, 0.0, 0.0),
            e(0.0, 1.0, 0.0),
            e(1.0, 1.0, 1e-12),
        ];
        let (det, edge) = tetrahedron_volume_and_edge(&coplanar);
        assert!(det < DEGENERATE_TETRAHEDRON * edge.powi(3));
        let coincident = [e(0.1, 0.2, 0.3); 4];
        assert_eq!(tetrahedron_volume_and_edge(&coincident), (0.0, 0.0));
    }
}
