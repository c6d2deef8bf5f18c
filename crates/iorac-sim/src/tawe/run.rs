//! Spec tawe.md §12, est. §1.9-1.11, experiments §0 and §2: the multi-rate TAWE closed loop.
//! The plant (constrained forward dynamics) is integrated by RK4 at the sim rate with its
//! inputs held over each step; at the control instants (1-based samples n = k, 2k, ...,
//! t = (n - 1) h) the WKI filter is stepped first (identified kinematics: IMU measurement
//! of the current state plus the noise sample), then the controller, whose servo torques
//! are held (zero before the first instant).
//!
//! With identified kinematics a 30 s initialisation precedes the run: the plant starts at
//! rest, a computed-torque "user" on the true reduced model tracks the first 30 s of the
//! reference through the wrist inputs at every plant step (servos off, no tremor or
//! disturbance), and the filter runs on measurements whose noise is read at t + 120 s. The
//! run restarts the plant at the initial state and the filter from the stored state and
//! covariance.
//!
//! Per sample n the record holds the state before step n, the controller's estimate of the
//! wrist (held between instants), the held servo command, the disturbance and tremor of
//! step n, and the constraint residual.

use iorac_estimation::quaternion::{angle_between, euler_from_quaternion};
use iorac_estimation::wki::{WkiCovariance, WkiError, WkiFilter, WkiState, WristGeometry};
use nalgebra::{DVector, Vector6};

use super::control::{ControlSideError, Kinematics, TaweController};
use super::instant::{ControlInstant, ImuSample, InstantError};
use super::plant::PlantError;
use super::scenario::{CouplingSource, InitialState, NoiseIndexing, TaweScenario};
use crate::error::SimError;
use crate::integrate::Rk4;
use crate::recorder::Recorder;

/// Errors of a TAWE run: what failed, in which phase, at which time.
#[derive(Debug, thiserror::Error)]
pub enum TaweError {
    /// The plant failed.
    #[error("{phase} at t = {t} s: plant: {source}")]
    Plant {
        /// "initialisation" or "run".
        phase: &'static str,
        /// Time (s).
        t: f64,
        /// The error.
        #[source]
        source: Box<PlantError>,
    },
    /// The controller failed.
    #[error("{phase} at t = {t} s: {source}")]
    Control {
        /// Phase.
        phase: &'static str,
        /// Time (s).
        t: f64,
        /// The error.
        #[source]
        source: Box<ControlSideError>,
    },
    /// The WKI filter failed.
    #[error("{phase} at t = {t} s: WKI filter: {source}")]
    Filter {
        /// Phase.
        phase: &'static str,
        /// Time (s).
        t: f64,
        /// The error.
        #[source]
        source: WkiError,
    },
    /// A simulator building block failed.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// A shared initialisation failed in another scenario of the same process.
    #[error("initialisation (shared): {message}")]
    Cached {
        /// The original error.
        message: String,
    },
}

/// Column names of the per-sample record.
pub const RECORD_COLUMNS: [&str; 26] = [
    "t",
    "r_rud",
    "r_fe",
    "rdot_rud",
    "rdot_fe",
    "theta_rud",
    "theta_fe",
    "theta_sp",
    "eps_rud",
    "eps_fe",
    "q_hat_rud",
    "q_hat_fe",
    "q_hat_sp",
    "qdot_rud",
    "qdot_fe",
    "qdot_sp",
    "qdot_hat_rud",
    "qdot_hat_fe",
    "qdot_hat_sp",
    "u_user_rud",
    "u_user_fe",
    "u_servo1",
    "u_servo2",
    "w_servo1",
    "w_servo2",
    "residual",
];

/// Wrist-identification quality against the true geometry (experiments §2.2).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct WkiQuality {
    /// Time (s) of the evaluation (in its phase).
    pub t: f64,
    /// `E(mu0_hat) - E(mu0)` (deg; roll, pitch, yaw).
    pub mu0_euler_error_deg: [f64; 3],
    /// Rotation angle between `mu0_hat` and `mu0` (deg).
    pub mu0_angle_error_deg: f64,
    /// `|d0_hat - d0|` (mm).
    pub d0_error_mm: f64,
    /// `|d1_hat - d1|` (mm).
    pub d1_error_mm: f64,
    /// The filter's `c_w`.
    pub c_w: f64,
}

impl WkiQuality {
    /// The quality of the filter state `filter` at time `t`.
    pub fn of(filter: &WkiFilter, t: f64) -> Self {
        let truth = WristGeometry::reference_true();
        let e_hat = euler_from_quaternion(&filter.mu0());
        let e_true = euler_from_quaternion(&truth.mu0);
        let d = (e_hat - e_true).map(f64::to_degrees);
        Self {
            t,
            mu0_euler_error_deg: [d[0], d[1], d[2]],
            mu0_angle_error_deg: angle_between(&filter.mu0(), &truth.mu0).to_degrees(),
            d0_error_mm: (filter.d0() - truth.d0).norm() * 1e3,
            d1_error_mm: (filter.d1() - truth.d1).norm() * 1e3,
            c_w: filter.c_w(),
        }
    }
}

/// The record of one TAWE scenario.
#[derive(Clone, Debug)]
pub struct TaweRecord {
    /// Per-sample record ([`RECORD_COLUMNS`]).
    pub samples: Recorder,
    /// Estimate snapshots: `t`, the parameter estimates, and for identified kinematics the
    /// filter's `c_w`, `d0`/`d1` errors (mm) and `mu0` angle error (deg).
    pub estimates: Recorder,
    /// Parameter names (block order).
    pub parameter_names: Vec<String>,
    /// Filter quality at the end of the initialisation (identified kinematics).
    pub wki_after_warmup: Option<WkiQuality>,
    /// Filter quality at the end of the run (identified kinematics).
    pub wki_after_run: Option<WkiQuality>,
    /// Largest constraint residual `max |r(q)|` over the run.
    pub max_residual: f64,
    /// Largest constraint residual after the first second (the zero initial state starts
    /// open by up to 2e-5).
    pub max_residual_after_1s: f64,
    /// How often the controller model's wrist placements followed a new filter geometry.
    pub geometry_updates: usize,
    /// The final parameter estimates.
    pub final_estimates: Vec<f64>,
}

/// The stored filter after the initialisation.
#[derive(Clone, Debug)]
pub struct WarmupResult {
    /// Posterior state.
    pub state: WkiState,
    /// Posterior covariance.
    pub covariance: WkiCovariance,
    /// Its quality.
    pub quality: WkiQuality,
}

struct Workspace {
    rk4: Rk4,
    x: DVector<f64>,
    r: [f64; 2],
    rdot: [f64; 2],
    rddot: [f64; 2],
    user: [f64; 2],
    w: [f64; 2],
}

/// Buffers of the two noise signals.
#[derive(Default)]
struct NoiseBuffers {
    displacement: [f64; 3],
    euler: [f64; 3],
}

impl Workspace {
    fn new(n: usize) -> Self {
        Self {
            rk4: Rk4::new(2 * n),
            x: DVector::zeros(2 * n),
            r: [0.0; 2],
            rdot: [0.0; 2],
            rddot: [0.0; 2],
            user: [0.0; 2],
            w: [0.0; 2],
        }
    }
}

fn noise_at(sc: &TaweScenario, t: f64, b: &mut NoiseBuffers) -> Result<Vector6<f64>, SimError> {
    match &sc.signals.noise {
        Some((d, e)) => {
            d.eval_value(t, &mut b.displacement)?;
            e.eval_value(t, &mut b.euler)?;
            Ok(Vector6::new(
                b.displacement[0],
                b.displacement[1],
                b.displacement[2],
                b.euler[0],
                b.euler[1],
                b.euler[2],
            ))
        }
        None => Ok(Vector6::zeros()),
    }
}

fn initial_state(sc: &mut TaweScenario, phase: &'static str) -> Result<DVector<f64>, TaweError> {
    let n = sc.plant.nq();
    let mut x = DVector::zeros(2 * n);
    if sc.file.initial.state == InitialState::Consistent {
        let (q, qd) = sc
            .plant
            .consistent_state(&[0.0, 0.0], &[0.0, 0.0])
            .map_err(|e| TaweError::Plant {
                phase,
                t: 0.0,
                source: Box::new(e.into()),
            })?;
        x.as_mut_slice()[..n].copy_from_slice(&q);
        x.as_mut_slice()[n..].copy_from_slice(&qd);
    }
    Ok(x)
}

/// The WKI initialisation of est. §1.9 (module doc).
pub fn warm_up(sc: &mut TaweScenario) -> Result<WarmupResult, TaweError> {
    const PHASE: &str = "initialisation";
    let n = sc.plant.nq();
    let mut filter = WkiFilter::new(&sc.wki).map_err(|source| TaweError::Filter {
        phase: PHASE,
        t: 0.0,
        source,
    })?;
    let mut ws = Workspace::new(n);
    let mut nb = NoiseBuffers::default();
    ws.x = initial_state(sc, PHASE)?;
    let h = sc.step;
    let offset = sc.file.timing.warmup_noise_offset_s;
    let total = sc.warmup_samples;
    for k in 1..=total {
        let t = sc.time_of(k);
        sc.signals
            .reference
            .eval(t, &mut ws.r, &mut ws.rdot, &mut ws.rddot)?;
        let (q, qdot) = ws.x.as_slice().split_at(n);
        ws.user = sc
            .plant
            .warmup_user_torque(q, qdot, &ws.r, &ws.rdot, &ws.rddot)
            .map_err(|source| TaweError::Plant {
                phase: PHASE,
                t,
                source: Box::new(source),
            })?;
        if k % sc.control_every == 0 {
            let noise = noise_at(sc, t + offset, &mut nb)?;
            let (u, _) = sc
                .plant
                .imu_measurement(q, qdot, &noise)
                .map_err(|source| TaweError::Plant {
                    phase: PHASE,
                    t,
                    source: Box::new(source),
                })?;
            filter.step(&u).map_err(|source| TaweError::Filter {
                phase: PHASE,
                t,
                source,
            })?;
        }
        if k == total {
            break;
        }
        step_plant(sc, &mut ws, t, h, [0.0, 0.0], PHASE)?;
    }
    Ok(WarmupResult {
        state: *filter.state(),
        covariance: *filter.covariance(),
        quality: WkiQuality::of(&filter, sc.time_of(total)),
    })
}

fn step_plant(
    sc: &mut TaweScenario,
    ws: &mut Workspace,
    t: f64,
    h: f64,
    servo: [f64; 2],
    phase: &'static str,
) -> Result<(), TaweError> {
    let plant = &mut sc.plant;
    let user = ws.user;
    ws.rk4.try_step(
        |ts, x, dx| {
            plant
                .derivative(x.as_slice(), user, servo, dx.as_mut_slice())
                .map_err(|e| TaweError::Plant {
                    phase,
                    t: ts,
                    source: Box::new(e.into()),
                })
        },
        t,
        h,
        &mut ws.x,
    )
}

/// Runs a scenario: the initialisation (identified kinematics), then the run.
/// `progress(done, total)` is called every 4096 samples.
pub fn run_scenario(
    sc: &mut TaweScenario,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<TaweRecord, TaweError> {
    let warmup = match sc.kinematics {
        Kinematics::Identified => Some(warm_up(sc)?),
        Kinematics::Known => None,
    };
    run_after_warmup(sc, warmup.as_ref(), progress)
}

/// Initialisations shared between scenarios of one process (e.g. `iorac reproduce`): the
/// WKI initialisation depends only on the plant, the timing, the initial state, the
/// reference and noise signals and the filter settings, so scenarios that agree on these
/// (Fig. 6 d, e, f and variants) compute it once. Thread-safe; a scenario that asks while
/// another thread computes the same initialisation waits for it.
#[derive(Debug, Default)]
pub struct WarmupCache {
    entries: std::sync::Mutex<Vec<(String, WarmupCell)>>,
}

type WarmupCell = std::sync::Arc<std::sync::OnceLock<Result<WarmupResult, String>>>;

impl WarmupCache {
    /// An empty cache.
    pub fn new() -> Self {
        Self::default()
    }

    /// What the initialisation of `sc` depends on.
    fn key(sc: &TaweScenario) -> String {
        let f = &sc.file;
        format!(
            "{}|{:?}|{:?}|{}|{}|{}|{}|{}|{:?}|{:?}|{:?}",
            sc.plant_source.display(),
            f.initial.state,
            f.defects.velocity_product,
            f.timing.sim_rate_hz,
            f.timing.control_rate_hz,
            sc.warmup_samples,
            f.timing.warmup_noise_offset_s,
            f.signals.seed,
            f.signals.noise,
            sc.wki,
            sc.signals.reference,
        )
    }

    /// The initialisation of `sc`, computed at most once per key.
    pub fn warm_up(&self, sc: &mut TaweScenario) -> Result<WarmupResult, TaweError> {
        let key = Self::key(sc);
        let cell = {
            let mut entries = match self.entries.lock() {
                Ok(g) => g,
                Err(p) => p.into_inner(),
            };
            match entries.iter().find(|(k, _)| *k == key) {
                Some((_, c)) => c.clone(),
                None => {
                    let c = WarmupCell::default();
                    entries.push((key, c.clone()));
                    c
                }
            }
        };
        let mut failure = None;
        let r = cell.get_or_init(|| match warm_up(sc) {
            Ok(w) => Ok(w),
            Err(e) => {
                let text = e.to_string();
                failure = Some(e);
                Err(text)
            }
        });
        if let Some(e) = failure {
            return Err(e);
        }
        r.clone().map_err(|message| TaweError::Cached { message })
    }
}

/// [`run_scenario`] with the initialisation taken from (or stored in) `cache`.
pub fn run_scenario_cached(
    sc: &mut TaweScenario,
    cache: &WarmupCache,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<TaweRecord, TaweError> {
    let warmup = match sc.kinematics {
        Kinematics::Identified => Some(cache.warm_up(sc)?),
        Kinematics::Known => None,
    };
    run_after_warmup(sc, warmup.as_ref(), progress)
}

fn instant_error(phase: &'static str, t: f64, e: InstantError) -> TaweError {
    match e {
        InstantError::Filter(source) => TaweError::Filter { phase, t, source },
        InstantError::Control(source) => TaweError::Control {
            phase,
            t,
            source: Box::new(source),
        },
    }
}

/// The controller of a run (with the filter restored from `warmup` for identified
/// kinematics), its `J_w` fixed at the configuration `q0` (model order).
pub fn control_instant(
    sc: &TaweScenario,
    warmup: Option<&WarmupResult>,
    q0: &[f64],
) -> Result<ControlInstant, TaweError> {
    const PHASE: &str = "run";
    let filter_err = |source: WkiError| TaweError::Filter {
        phase: PHASE,
        t: 0.0,
        source,
    };
    let filter = match warmup {
        Some(w) => {
            let mut f = WkiFilter::new(&sc.wki).map_err(filter_err)?;
            f.set_state(w.state, w.covariance).map_err(filter_err)?;
            Some(f)
        }
        None => None,
    };
    let coupling = sc.file.defects.c_w;
    let filter_step = sc.wki.parameters.dt;
    let (geometry, c_w) = match &filter {
        Some(f) => (
            Some(WristGeometry {
                mu0: f.mu0(),
                d0: f.d0(),
                d1: f.d1(),
            }),
            match coupling {
                CouplingSource::Estimate => f.c_w(),
                CouplingSource::FilterStep => filter_step,
            },
        ),
        None => (None, 0.5),
    };
    let controller = TaweController::new(
        sc.controller_model.clone(),
        &sc.controller_source.display().to_string(),
        sc.controller_source
            .parent()
            .unwrap_or_else(|| std::path::Path::new(".")),
        sc.kinematics,
        sc.controller.clone(),
        geometry,
        c_w,
        q0,
    )
    .map_err(|source| TaweError::Control {
        phase: PHASE,
        t: 0.0,
        source: Box::new(source),
    })?;
    Ok(match filter {
        Some(f) => ControlInstant::identified(controller, f, coupling, filter_step),
        None => ControlInstant::known(controller),
    })
}

/// The run of a scenario from a stored initialisation (`None` for known kinematics).
pub fn run_after_warmup(
    sc: &mut TaweScenario,
    warmup: Option<&WarmupResult>,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<TaweRecord, TaweError> {
    const PHASE: &str = "run";
    let n = sc.plant.nq();
    let wrist = sc.plant.wrist();
    let h = sc.step;
    let period = sc.control_every as f64 * h;
    let mut ws = Workspace::new(n);
    let mut nb = NoiseBuffers::default();
    ws.x = initial_state(sc, PHASE)?;
    let q0: Vec<f64> = ws.x.as_slice()[..n].to_vec();
    let mut instant = control_instant(sc, warmup, &q0)?;
    let identified = instant.filter().is_some();
    let controller = instant.controller();
    let names = controller.parameter_names();
    let np = names.len();
    let mut estimate_names = vec!["t".to_string()];
    estimate_names.extend(names.iter().map(|p| format!("p_hat.{p}")));
    if identified {
        for s in [
            "wki.c_w",
            "wki.d0_error_mm",
            "wki.d1_error_mm",
            "wki.mu0_error_deg",
        ] {
            estimate_names.push(s.into());
        }
    }
    let every = ((sc.file.output.parameter_every_s / period).round() as usize).max(1);
    let total = sc.samples;
    let mut samples = Recorder::new(RECORD_COLUMNS, total)?;
    let mut estimates = Recorder::new(
        estimate_names.clone(),
        total / (every * sc.control_every) + 2,
    )?;
    let mut row = [0.0; RECORD_COLUMNS.len()];
    let mut est_row = vec![0.0; estimate_names.len()];
    let mut servo = [0.0; 2];
    let mut q_hat = [0.0; 3]; // RUD, FE, SP
    let mut qdot_hat = [0.0; 3];
    let frozen_noise = noise_at(
        sc,
        sc.file.timing.warmup_s + sc.file.timing.warmup_noise_offset_s,
        &mut nb,
    )?;
    let mut max_residual: f64 = 0.0;
    let mut max_residual_late: f64 = 0.0;
    let mut controls = 0usize;
    for k in 1..=total {
        let t = sc.time_of(k);
        sc.signals
            .reference
            .eval(t, &mut ws.r, &mut ws.rdot, &mut ws.rddot)?;
        match &sc.signals.tremor {
            Some(s) => s.eval_value(t, &mut ws.user)?,
            None => ws.user = [0.0; 2],
        }
        match &sc.signals.disturbance {
            Some(s) => s.eval_value(t, &mut ws.w)?,
            None => ws.w = [0.0; 2],
        }
        if k % sc.control_every == 0 {
            let (q, qdot) = ws.x.as_slice().split_at(n);
            let measured = if identified {
                let noise = match sc.file.defects.noise {
                    NoiseIndexing::Running => noise_at(sc, t, &mut nb)?,
                    NoiseIndexing::Frozen => frozen_noise,
                };
                Some(
                    sc.plant
                        .imu_measurement(q, qdot, &noise)
                        .map_err(|source| TaweError::Plant {
                            phase: PHASE,
                            t,
                            source: Box::new(source),
                        })?,
                )
            } else {
                None
            };
            let imu = measured.as_ref().map(|(u, omega)| ImuSample {
                input: u,
                body_rate: omega,
            });
            servo = instant
                .step(t, q, qdot, imu, &ws.r, &ws.rdot, &ws.rddot, period)
                .map_err(|e| instant_error(PHASE, t, e))?;
            q_hat = instant.wrist_angles();
            qdot_hat = instant.wrist_rates();
            if controls.is_multiple_of(every) {
                est_row[0] = t;
                est_row[1..1 + np]
                    .copy_from_slice(instant.controller().controller().p_hat().as_slice());
                if let Some(f) = instant.filter() {
                    let qual = WkiQuality::of(f, t);
                    est_row[1 + np] = qual.c_w;
                    est_row[2 + np] = qual.d0_error_mm;
                    est_row[3 + np] = qual.d1_error_mm;
                    est_row[4 + np] = qual.mu0_angle_error_deg;
                }
                estimates.push_row(&est_row)?;
            }
            controls += 1;
        }
        let (q, qdot) = ws.x.as_slice().split_at(n);
        let residual = sc.plant.residual_norm(q).map_err(|e| TaweError::Plant {
            phase: PHASE,
            t,
            source: Box::new(e.into()),
        })?;
        max_residual = max_residual.max(residual);
        if t >= 1.0 {
            max_residual_late = max_residual_late.max(residual);
        }
        row[0] = t;
        row[1] = ws.r[0];
        row[2] = ws.r[1];
        row[3] = ws.rdot[0];
        row[4] = ws.rdot[1];
        row[5] = q[wrist.rud];
        row[6] = q[wrist.fe];
        row[7] = q[wrist.sp];
        row[8] = q[wrist.rud] - ws.r[0];
        row[9] = q[wrist.fe] - ws.r[1];
        row[10..13].copy_from_slice(&q_hat);
        row[13] = qdot[wrist.rud];
        row[14] = qdot[wrist.fe];
        row[15] = qdot[wrist.sp];
        row[16..19].copy_from_slice(&qdot_hat);
        row[19] = ws.user[0];
        row[20] = ws.user[1];
        row[21] = servo[0];
        row[22] = servo[1];
        row[23] = ws.w[0];
        row[24] = ws.w[1];
        row[25] = residual;
        samples.push_row(&row)?;
        if k % 4096 == 0 || k == total {
            progress(k, total);
        }
        if k == total {
            break;
        }
        let applied = [servo[0] + ws.w[0], servo[1] + ws.w[1]];
        step_plant(sc, &mut ws, t, h, applied, PHASE)?;
    }
    Ok(TaweRecord {
        samples,
        estimates,
        parameter_names: names,
        wki_after_warmup: warmup.map(|w| w.quality),
        wki_after_run: instant
            .filter()
            .map(|f| WkiQuality::of(f, sc.time_of(total))),
        max_residual,
        max_residual_after_1s: max_residual_late,
        geometry_updates: instant.controller().geometry_updates(),
        final_estimates: instant
            .controller()
            .controller()
            .p_hat()
            .as_slice()
            .to_vec(),
    })
}
