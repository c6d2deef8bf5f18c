//! A safety supervisor between the controller and the actuators: it bounds the torque each
//! actuator channel receives and brings the device to a configured safe state on a fault,
//! instead of aborting. Per control period:
//!
//! 1. [`Supervisor::admit`] checks the measurement: time advances, the measurement is not
//!    older than a limit (watchdog), `q`, `qdot` and the constraint residual are finite and
//!    the residual is below its limit. A failed check is a [`Fault`]: the safe state starts in
//!    this very period (the controller is not run).
//! 2. [`Supervisor::actuate`] turns the controller's command (or its absence, when the
//!    controller failed) into the applied torque. In normal operation, per channel, in order:
//!    * torque-rate limit `|u - u_prev| <= rate T` over the control period `T` (from zero
//!      torque in the first period);
//!    * soft joint range and velocity limit, in the form of the URDF `<safety_controller>`
//!      (ROS wiki, "pr2_controller_manager/safety_limits"): the velocity is bounded by
//!      `v_max` and, near the soft range, by `k_position (upper - q)` and
//!      `k_position (lower - q)`; the torque is bounded by
//!      `-k_velocity (qdot - v_bound)` on each side. A joint moving towards a soft limit is
//!      braked so that its velocity decays with the distance; in the overdamped case
//!      `k_velocity >= 4 M k_position` (M the joint's inertia) and without an outside torque
//!      pushing it, a joint entering with `qdot <= k_position (upper - q)` approaches the limit
//!      without crossing it; a constant outside torque `f` towards the limit moves the rest
//!      point beyond it by `f / (k_velocity k_position)`;
//!    * torque saturation `|u| <= u_max` (last, so it always holds).
//!
//!    In the safe state the torque is zero, a damping brake `-d qdot`, or a hold
//!    `-k (q - q_hold) - d qdot` about the position at entry, saturated (not rate limited: the
//!    safe state applies at once). The safe state is latched, or left after a number of
//!    valid periods.
//!
//! Every intervention is counted per kind and channel ([`InterventionCounts`]); the last
//! period's flags ([`SupervisorStatus`]) can be recorded as a time series, and the
//! coordinates whose command was limited are reported to the controller's anti-windup
//! ([`crate::Controller::adapt`]). Channel `i` acts on measured coordinate
//! `joints[i].coordinate` and a positive torque accelerates it positively (one motor per
//! joint, `J_u = I`). Allocation-free after construction; no locks, no I/O.

use crate::error::{check_len, ControlError, Result};

/// A soft joint range (rad), strictly inside the hard range.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SoftRange {
    /// Soft lower limit (rad).
    pub lower: f64,
    /// Soft upper limit (rad).
    pub upper: f64,
}

/// The limits and safe-state gains of one actuator channel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimits {
    /// Index of the measured coordinate the channel drives (into `q`).
    pub coordinate: usize,
    /// `|u| <= torque_limit` (N m; the URDF `<limit effort>`).
    pub torque_limit: Option<f64>,
    /// `|du/dt| <= torque_rate_limit` (N m/s).
    pub torque_rate_limit: Option<f64>,
    /// Soft joint range (rad).
    pub soft_range: Option<SoftRange>,
    /// `|qdot| <= velocity_limit` (rad/s; the URDF `<limit velocity>`).
    pub velocity_limit: Option<f64>,
    /// `k_position` (1/s): velocity allowed per rad of distance to a soft limit.
    pub position_gain: f64,
    /// `k_velocity` (N m s/rad): torque per rad/s of velocity beyond its bound.
    pub velocity_gain: f64,
    /// Damping of the brake and hold safe states (N m s/rad).
    pub brake_damping: f64,
    /// Stiffness of the hold safe state (N m/rad).
    pub hold_stiffness: f64,
}

impl JointLimits {
    /// A channel without limits on `coordinate`.
    pub fn unlimited(coordinate: usize) -> Self {
        Self {
            coordinate,
            torque_limit: None,
            torque_rate_limit: None,
            soft_range: None,
            velocity_limit: None,
            position_gain: 0.0,
            velocity_gain: 0.0,
            brake_damping: 0.0,
            hold_stiffness: 0.0,
        }
    }

    /// The limits of a URDF `<limit lower upper effort velocity>` (each optional): torque
    /// limit `effort`, velocity limit `velocity`, and the soft range `[lower + margin,
    /// upper - margin]` when both positions are given (`margin >= 0` rad). Gains are left at
    /// zero; set them (they are required when a range or velocity limit is set).
    pub fn from_urdf_limit(
        coordinate: usize,
        lower: Option<f64>,
        upper: Option<f64>,
        effort: Option<f64>,
        velocity: Option<f64>,
        margin: f64,
    ) -> Self {
        let mut l = Self::unlimited(coordinate);
        l.torque_limit = effort;
        l.velocity_limit = velocity;
        if let (Some(lo), Some(hi)) = (lower, upper) {
            l.soft_range = Some(SoftRange {
                lower: lo + margin,
                upper: hi - margin,
            });
        }
        l
    }
}

/// The watchdog on time and measurement age.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Watchdog {
    /// Largest accepted `t - measured_at` (s); `None`: ages are not checked.
    pub max_measurement_age: Option<f64>,
    /// Whether `t` must increase strictly from one period to the next.
    pub require_time_advance: bool,
}

impl Default for Watchdog {
    fn default() -> Self {
        Self {
            max_measurement_age: None,
            require_time_advance: true,
        }
    }
}

/// What the actuators receive while the supervisor is in the safe state.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum SafeState {
    /// Zero torque.
    #[default]
    ZeroTorque,
    /// `-brake_damping qdot` per channel.
    DampingBrake,
    /// `-hold_stiffness (q - q_hold) - brake_damping qdot` about the position at entry.
    Hold,
}

/// When the supervisor leaves the safe state.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Recovery {
    /// Never (until [`Supervisor::reset`]).
    #[default]
    Latch,
    /// After `n >= 1` consecutive valid periods: the n-th runs the controller again (the
    /// safe state lasts the fault period and `n - 1` more).
    AfterValidPeriods(u32),
}

/// The supervisor's configuration.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct SupervisorConfig {
    /// One entry per actuator channel.
    pub joints: Vec<JointLimits>,
    /// Time and age checks.
    pub watchdog: Watchdog,
    /// Largest accepted constraint residual (closed chains; units of the residual).
    pub max_constraint_residual: Option<f64>,
    /// The safe state.
    pub safe_state: SafeState,
    /// Leaving the safe state.
    pub recovery: Recovery,
}

/// The measurement of one control period.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measurement<'a> {
    /// Controller time (s).
    pub t: f64,
    /// Time the measurement was taken (s); `t` if not tracked.
    pub measured_at: f64,
    /// Joint positions (n_q).
    pub q: &'a [f64],
    /// Joint velocities (n_q).
    pub qdot: &'a [f64],
    /// Constraint residual of a closed chain, if any.
    pub constraint_residual: Option<f64>,
}

/// A condition that sends the supervisor to the safe state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fault {
    /// `t` did not advance (or is not finite).
    ClockNotAdvancing,
    /// The measurement is older than the limit (or from the future).
    StaleMeasurement,
    /// A measured position or velocity is not finite.
    NonFiniteMeasurement,
    /// A commanded torque is not finite.
    NonFiniteCommand,
    /// The constraint residual exceeds its limit (or is not finite).
    ConstraintResidual,
    /// The controller returned an error (no command).
    ControllerError,
}

/// Number of fault kinds.
pub const FAULT_KINDS: usize = 6;

impl Fault {
    /// Every kind, in counter order.
    pub const ALL: [Fault; FAULT_KINDS] = [
        Fault::ClockNotAdvancing,
        Fault::StaleMeasurement,
        Fault::NonFiniteMeasurement,
        Fault::NonFiniteCommand,
        Fault::ConstraintResidual,
        Fault::ControllerError,
    ];
    /// Snake-case name (for column and summary keys).
    pub fn name(self) -> &'static str {
        match self {
            Fault::ClockNotAdvancing => "clock_not_advancing",
            Fault::StaleMeasurement => "stale_measurement",
            Fault::NonFiniteMeasurement => "non_finite_measurement",
            Fault::NonFiniteCommand => "non_finite_command",
            Fault::ConstraintResidual => "constraint_residual",
            Fault::ControllerError => "controller_error",
        }
    }
    fn index(self) -> usize {
        self as usize
    }
}

/// A per-channel intervention.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointIntervention {
    /// The torque was clipped to its limit.
    TorqueSaturation,
    /// The torque change was clipped to the rate limit.
    TorqueRate,
    /// The torque was bounded by the soft joint range.
    PositionLimit,
    /// The torque was bounded by the velocity limit.
    VelocityLimit,
    /// The channel's measured position or velocity was not finite.
    NonFiniteMeasurement,
    /// The channel's commanded torque was not finite.
    NonFiniteCommand,
}

/// Number of per-channel intervention kinds.
pub const JOINT_INTERVENTION_KINDS: usize = 6;

impl JointIntervention {
    /// Every kind, in counter order.
    pub const ALL: [JointIntervention; JOINT_INTERVENTION_KINDS] = [
        JointIntervention::TorqueSaturation,
        JointIntervention::TorqueRate,
        JointIntervention::PositionLimit,
        JointIntervention::VelocityLimit,
        JointIntervention::NonFiniteMeasurement,
        JointIntervention::NonFiniteCommand,
    ];
    /// Snake-case name (for column and summary keys).
    pub fn name(self) -> &'static str {
        match self {
            JointIntervention::TorqueSaturation => "torque_saturation",
            JointIntervention::TorqueRate => "torque_rate",
            JointIntervention::PositionLimit => "position_limit",
            JointIntervention::VelocityLimit => "velocity_limit",
            JointIntervention::NonFiniteMeasurement => "non_finite_measurement",
            JointIntervention::NonFiniteCommand => "non_finite_command",
        }
    }
    fn index(self) -> usize {
        self as usize
    }
    /// Whether the intervention changes the applied torque (what the anti-windup reacts to).
    pub fn limits_command(self) -> bool {
        matches!(
            self,
            JointIntervention::TorqueSaturation
                | JointIntervention::TorqueRate
                | JointIntervention::PositionLimit
                | JointIntervention::VelocityLimit
        )
    }
}

/// The supervisor's state after the last period.
#[derive(Clone, Debug, PartialEq)]
pub struct SupervisorStatus {
    t: f64,
    safe_state: bool,
    cause: Option<Fault>,
    fault: Option<Fault>,
    flags: Vec<[bool; JOINT_INTERVENTION_KINDS]>,
    limited_coordinates: Vec<bool>,
    commanded: Vec<f64>,
    applied: Vec<f64>,
}

impl SupervisorStatus {
    /// Time of the period.
    pub fn t(&self) -> f64 {
        self.t
    }
    /// Whether the safe state was applied in this period.
    pub fn is_safe_state(&self) -> bool {
        self.safe_state
    }
    /// The fault that started the current safe state.
    pub fn cause(&self) -> Option<Fault> {
        self.cause
    }
    /// The fault detected in this period, if any.
    pub fn fault(&self) -> Option<Fault> {
        self.fault
    }
    /// Whether intervention `kind` acted on channel `channel` in this period.
    pub fn active(&self, channel: usize, kind: JointIntervention) -> bool {
        self.flags.get(channel).is_some_and(|f| f[kind.index()])
    }
    /// Per coordinate, whether its channel's command was limited (for the anti-windup).
    pub fn limited_coordinates(&self) -> &[bool] {
        &self.limited_coordinates
    }
    /// The controller's command of this period (zeros when it did not run).
    pub fn commanded(&self) -> &[f64] {
        &self.commanded
    }
    /// The applied torque of this period.
    pub fn applied(&self) -> &[f64] {
        &self.applied
    }
}

/// Cumulative counts of interventions, faults and safe-state periods.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct InterventionCounts {
    joint: Vec<[u64; JOINT_INTERVENTION_KINDS]>,
    faults: [u64; FAULT_KINDS],
    /// Periods supervised.
    pub periods: u64,
    /// Periods spent in the safe state.
    pub safe_state_periods: u64,
    /// Entries into the safe state.
    pub safe_state_entries: u64,
}

impl InterventionCounts {
    /// Periods in which `kind` acted on `channel`.
    pub fn joint(&self, channel: usize, kind: JointIntervention) -> u64 {
        self.joint.get(channel).map_or(0, |c| c[kind.index()])
    }
    /// Periods in which `kind` was detected.
    pub fn fault(&self, kind: Fault) -> u64 {
        self.faults[kind.index()]
    }
    /// Sum over channels of `kind`.
    pub fn total(&self, kind: JointIntervention) -> u64 {
        self.joint.iter().map(|c| c[kind.index()]).sum()
    }
    /// Number of channels.
    pub fn channels(&self) -> usize {
        self.joint.len()
    }
}

/// The safety supervisor (module doc).
#[derive(Clone, Debug)]
pub struct Supervisor {
    config: SupervisorConfig,
    nq: usize,
    status: SupervisorStatus,
    counts: InterventionCounts,
    t_previous: Option<f64>,
    admitted: bool,
    awaiting_actuate: bool,
    valid_streak: u32,
    q: Vec<f64>,
    qdot: Vec<f64>,
    q_last_finite: Vec<f64>,
    hold: Vec<f64>,
    u_previous: Vec<f64>,
}

fn setting(s: String, message: String) -> ControlError {
    ControlError::Supervisor {
        setting: s,
        message,
    }
}

fn positive(what: String, v: Option<f64>, unit: &str) -> Result<()> {
    match v {
        Some(x) if !(x.is_finite() && x > 0.0) => Err(setting(
            what,
            format!("{x}; it must be finite and > 0 ({unit}), or absent for no limit"),
        )),
        _ => Ok(()),
    }
}

impl Supervisor {
    /// A supervisor for `nq` measured coordinates. Errors name the setting and what is
    /// allowed.
    pub fn new(config: SupervisorConfig, nq: usize) -> Result<Self> {
        for (i, j) in config.joints.iter().enumerate() {
            let name = |s: &str| format!("joint {i} {s}");
            if j.coordinate >= nq {
                return Err(setting(
                    name("coordinate"),
                    format!("{} is out of range (n_q = {nq})", j.coordinate),
                ));
            }
            positive(name("torque_limit"), j.torque_limit, "N m")?;
            positive(name("torque_rate_limit"), j.torque_rate_limit, "N m/s")?;
            positive(name("velocity_limit"), j.velocity_limit, "rad/s")?;
            if let Some(r) = j.soft_range {
                if !(r.lower.is_finite() && r.upper.is_finite() && r.lower < r.upper) {
                    return Err(setting(
                        name("soft_range"),
                        format!(
                            "[{}, {}]; need finite limits with lower < upper (rad); a URDF range narrower than twice the margin gives none",
                            r.lower, r.upper
                        ),
                    ));
                }
                if !(j.position_gain.is_finite() && j.position_gain > 0.0) {
                    return Err(setting(
                        name("position_gain"),
                        format!(
                            "{}; a soft range needs a finite k_position > 0 (1/s)",
                            j.position_gain
                        ),
                    ));
                }
            }
            if (j.soft_range.is_some() || j.velocity_limit.is_some())
                && !(j.velocity_gain.is_finite() && j.velocity_gain > 0.0)
            {
                return Err(setting(
                    name("velocity_gain"),
                    format!(
                        "{}; a soft range or velocity limit needs a finite k_velocity > 0 (N m s/rad)",
                        j.velocity_gain
                    ),
                ));
            }
            for (what, v, unit) in [
                ("brake_damping", j.brake_damping, "N m s/rad"),
                ("hold_stiffness", j.hold_stiffness, "N m/rad"),
            ] {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(setting(
                        name(what),
                        format!("{v}; it must be finite and >= 0 ({unit})"),
                    ));
                }
            }
            match config.safe_state {
                SafeState::DampingBrake if j.brake_damping <= 0.0 => {
                    return Err(setting(
                        name("brake_damping"),
                        "0; the damping-brake safe state needs brake_damping > 0 on every joint"
                            .into(),
                    ))
                }
                SafeState::Hold if j.hold_stiffness <= 0.0 => {
                    return Err(setting(
                        name("hold_stiffness"),
                        "0; the hold safe state needs hold_stiffness > 0 on every joint".into(),
                    ))
                }
                _ => {}
            }
        }
        positive(
            "watchdog max_measurement_age".into(),
            config.watchdog.max_measurement_age,
            "s",
        )?;
        positive(
            "max_constraint_residual".into(),
            config.max_constraint_residual,
            "units of the residual",
        )?;
        if config.recovery == Recovery::AfterValidPeriods(0) {
            return Err(setting(
                "recovery".into(),
                "after 0 valid periods; give at least 1, or latch".into(),
            ));
        }
        let n = config.joints.len();
        Ok(Self {
            status: SupervisorStatus {
                t: f64::NAN,
                safe_state: false,
                cause: None,
                fault: None,
                flags: vec![[false; JOINT_INTERVENTION_KINDS]; n],
                limited_coordinates: vec![false; nq],
                commanded: vec![0.0; n],
                applied: vec![0.0; n],
            },
            counts: InterventionCounts {
                joint: vec![[0; JOINT_INTERVENTION_KINDS]; n],
                faults: [0; FAULT_KINDS],
                periods: 0,
                safe_state_periods: 0,
                safe_state_entries: 0,
            },
            config,
            nq,
            t_previous: None,
            admitted: false,
            awaiting_actuate: false,
            valid_streak: 0,
            q: vec![0.0; nq],
            qdot: vec![0.0; nq],
            q_last_finite: vec![0.0; nq],
            hold: vec![0.0; nq],
            u_previous: vec![0.0; n],
        })
    }

    /// The configuration.
    pub fn config(&self) -> &SupervisorConfig {
        &self.config
    }
    /// The last period's state.
    pub fn status(&self) -> &SupervisorStatus {
        &self.status
    }
    /// Cumulative counts.
    pub fn counts(&self) -> &InterventionCounts {
        &self.counts
    }
    /// Number of actuator channels.
    pub fn channels(&self) -> usize {
        self.config.joints.len()
    }

    /// Leaves the safe state (operator reset) and forgets the previous torque and time.
    pub fn reset(&mut self) {
        self.status.safe_state = false;
        self.status.cause = None;
        self.valid_streak = 0;
        self.t_previous = None;
        self.u_previous.iter_mut().for_each(|u| *u = 0.0);
    }

    fn raise(&mut self, fault: Fault) {
        if self.status.fault.is_none() {
            self.status.fault = Some(fault);
            self.counts.faults[fault.index()] += 1;
        }
        self.valid_streak = 0;
        if !self.status.safe_state {
            self.status.safe_state = true;
            self.status.cause = Some(fault);
            self.counts.safe_state_entries += 1;
            self.hold.copy_from_slice(&self.q_last_finite);
        }
    }

    /// Phase 1 of a period: checks the measurement. Returns whether the controller may run
    /// (no fault and not in the safe state). Errors only on wrong sizes.
    pub fn admit(&mut self, m: &Measurement) -> Result<bool> {
        check_len("measured q", m.q.len(), self.nq)?;
        check_len("measured qdot", m.qdot.len(), self.nq)?;
        self.counts.periods += 1;
        self.status.fault = None;
        self.status.t = m.t;
        for f in &mut self.status.flags {
            *f = [false; JOINT_INTERVENTION_KINDS];
        }
        self.q.copy_from_slice(m.q);
        self.qdot.copy_from_slice(m.qdot);
        for (last, &q) in self.q_last_finite.iter_mut().zip(m.q) {
            if q.is_finite() {
                *last = q;
            }
        }
        let advanced = match self.t_previous {
            None => m.t.is_finite(),
            Some(p) => m.t.is_finite() && (!self.config.watchdog.require_time_advance || m.t > p),
        };
        if !advanced {
            self.raise(Fault::ClockNotAdvancing);
        } else {
            self.t_previous = Some(m.t);
        }
        if let Some(age) = self.config.watchdog.max_measurement_age {
            let a = m.t - m.measured_at;
            if !(a.is_finite() && (0.0..=age).contains(&a)) {
                self.raise(Fault::StaleMeasurement);
            }
        }
        let mut non_finite = m.q.iter().chain(m.qdot).any(|v| !v.is_finite());
        for (c, j) in self.config.joints.iter().enumerate() {
            if !(m.q[j.coordinate].is_finite() && m.qdot[j.coordinate].is_finite()) {
                self.status.flags[c][JointIntervention::NonFiniteMeasurement.index()] = true;
                non_finite = true;
            }
        }
        if non_finite {
            self.raise(Fault::NonFiniteMeasurement);
        }
        if let (Some(limit), Some(r)) = (self.config.max_constraint_residual, m.constraint_residual)
        {
            if !(r.is_finite() && r.abs() <= limit) {
                self.raise(Fault::ConstraintResidual);
            }
        }
        if self.status.fault.is_none() && self.status.safe_state {
            self.valid_streak = self.valid_streak.saturating_add(1);
            if let Recovery::AfterValidPeriods(n) = self.config.recovery {
                if self.valid_streak >= n {
                    self.status.safe_state = false;
                    self.status.cause = None;
                    self.valid_streak = 0;
                }
            }
        }
        self.admitted = !self.status.safe_state;
        self.awaiting_actuate = true;
        Ok(self.admitted)
    }

    /// Phase 2 of a period: the applied torque from the controller's `command` (`None` when
    /// the controller was not run or failed) into `torque` (one per channel); `period` is the
    /// time the torque is held (the control period), over which the rate limit allows
    /// `rate period` of change (also in the first period, from zero torque). Errors only on
    /// wrong sizes or a negative or non-finite period.
    pub fn actuate(
        &mut self,
        command: Option<&[f64]>,
        period: f64,
        torque: &mut [f64],
    ) -> Result<&SupervisorStatus> {
        if !(period.is_finite() && period >= 0.0) {
            return Err(ControlError::NonFinite {
                what: "control period",
                index: 0,
                value: period,
            });
        }
        if !self.awaiting_actuate {
            return Err(ControlError::Sequence(
                "actuate() needs admit() with this period's measurement first",
            ));
        }
        let n = self.config.joints.len();
        check_len("applied torque output", torque.len(), n)?;
        if let Some(u) = command {
            check_len("commanded torque", u.len(), n)?;
        }
        self.status.commanded.iter_mut().for_each(|v| *v = 0.0);
        if self.admitted && !self.status.safe_state {
            match command {
                None => self.raise(Fault::ControllerError),
                Some(u) => {
                    self.status.commanded.copy_from_slice(u);
                    let mut bad = false;
                    for (c, v) in u.iter().enumerate() {
                        if !v.is_finite() {
                            self.status.flags[c][JointIntervention::NonFiniteCommand.index()] =
                                true;
                            bad = true;
                        }
                    }
                    if bad {
                        self.raise(Fault::NonFiniteCommand);
                    }
                }
            }
        }
        self.admitted = false;
        self.awaiting_actuate = false;
        let safe = self.status.safe_state;
        #[allow(clippy::needless_range_loop)]
        for c in 0..n {
            let j = self.config.joints[c];
            let (q, qdot) = (self.q[j.coordinate], self.qdot[j.coordinate]);
            let finite = |v: f64| if v.is_finite() { v } else { 0.0 };
            let mut u = if safe {
                match self.config.safe_state {
                    SafeState::ZeroTorque => 0.0,
                    SafeState::DampingBrake => -j.brake_damping * finite(qdot),
                    SafeState::Hold => {
                        let e = if q.is_finite() {
                            q - self.hold[j.coordinate]
                        } else {
                            0.0
                        };
                        -j.hold_stiffness * e - j.brake_damping * finite(qdot)
                    }
                }
            } else {
                self.status.commanded[c]
            };
            let flags = &mut self.status.flags[c];
            if !safe {
                if let Some(rate) = j.torque_rate_limit {
                    let step = rate * period;
                    let prev = self.u_previous[c];
                    let clipped = u.clamp(prev - step, prev + step);
                    if clipped != u {
                        flags[JointIntervention::TorqueRate.index()] = true;
                        u = clipped;
                    }
                }
                if (j.soft_range.is_some() || j.velocity_limit.is_some()) && q.is_finite() {
                    let v_max = j.velocity_limit.unwrap_or(f64::INFINITY);
                    let (mut v_hi, mut v_lo) = (v_max, -v_max);
                    let (mut hi_from_range, mut lo_from_range) = (false, false);
                    if let Some(r) = j.soft_range {
                        let hi = j.position_gain * (r.upper - q);
                        let lo = j.position_gain * (r.lower - q);
                        if hi < v_hi {
                            v_hi = hi.max(-v_max);
                            hi_from_range = true;
                        }
                        if lo > v_lo {
                            v_lo = lo.min(v_max);
                            lo_from_range = true;
                        }
                    }
                    let u_hi = -j.velocity_gain * (qdot - v_hi);
                    let u_lo = -j.velocity_gain * (qdot - v_lo);
                    let kind = |from_range: bool| {
                        if from_range {
                            JointIntervention::PositionLimit
                        } else {
                            JointIntervention::VelocityLimit
                        }
                    };
                    if u > u_hi {
                        u = u_hi;
                        flags[kind(hi_from_range).index()] = true;
                    } else if u < u_lo {
                        u = u_lo;
                        flags[kind(lo_from_range).index()] = true;
                    }
                }
            }
            if let Some(limit) = j.torque_limit {
                let clipped = u.clamp(-limit, limit);
                if clipped != u {
                    flags[JointIntervention::TorqueSaturation.index()] = true;
                    u = clipped;
                }
            }
            if !u.is_finite() {
                u = 0.0;
            }
            self.status.applied[c] = u;
            self.u_previous[c] = u;
            torque[c] = u;
        }
        self.status
            .limited_coordinates
            .iter_mut()
            .for_each(|l| *l = false);
        for c in 0..n {
            let limited = JointIntervention::ALL
                .iter()
                .any(|k| k.limits_command() && self.status.flags[c][k.index()]);
            if limited {
                self.status.limited_coordinates[self.config.joints[c].coordinate] = true;
            }
            for k in JointIntervention::ALL {
                if self.status.flags[c][k.index()] {
                    self.counts.joint[c][k.index()] += 1;
                }
            }
        }
        if safe {
            self.counts.safe_state_periods += 1;
        }
        Ok(&self.status)
    }
}
