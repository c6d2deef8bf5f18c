//! The warm-up phase: before the run, the estimator is initialised on a plant moved by
//! another driver (the computed-torque wearer of [`crate::sim_plant`], motors off, no
//! disturbance or user-torque signal), with its measurement noise read at `t + offset`.
//! The run then restarts the plant at the initial state and the estimator from the
//! warm-up's final state. A [`WarmupCache`] computes each distinct warm-up once per
//! process (scenarios and variants that agree on everything it depends on share it).

use std::sync::{Arc, Mutex, OnceLock};

use nalgebra::DVector;

use crate::integrate::Rk4;
use crate::runner::RunError;
use crate::scenario::description::RunDescription;
use crate::sim_plant::SimulatedPlant;
use crate::wrist_estimator::{FilterState, WristEstimator};

/// Runs the warm-up of `description` (which must have an estimator and a warm-up).
pub fn warm_up(description: &RunDescription) -> Result<FilterState, RunError> {
    const PHASE: &str = "warm-up";
    let (Some(e), Some(w)) = (&description.estimator, &description.warmup) else {
        return Err(RunError::Setup {
            message: "a warm-up needs an [estimator] and a [warmup] section".into(),
        });
    };
    let timing = &description.timing;
    let controlled = &description.controller.controlled;
    let m = controlled.len();
    let mut plant = SimulatedPlant::new(&description.plant, controlled);
    let model = plant.model().clone();
    let mut estimator = WristEstimator::new(e, &model, None)
        .map_err(|source| RunError::estimator(PHASE, 0.0, source))?;
    let n = plant.nq();
    let nu = description.plant.nu();
    let mut x = DVector::from_column_slice(&description.plant.initial_state);
    let mut rk4 = Rk4::new(2 * n);
    let (mut r, mut rdot, mut rddot) = (vec![0.0; m], vec![0.0; m], vec![0.0; m]);
    let mut user = vec![0.0; description.plant.user_torques.len()];
    let motors_off = vec![0.0; nu];
    let total = w.samples;
    let h = timing.step;
    for k in 1..=total {
        let t = timing.time_of(k);
        description
            .signals
            .reference
            .eval(t, &mut r, &mut rdot, &mut rddot)?;
        let (q, qdot) = x.as_slice().split_at(n);
        plant
            .computed_torque_user(q, qdot, &r, &rdot, &rddot, &mut user)
            .map_err(|source| RunError::plant(PHASE, t, source))?;
        if k % timing.control_every == 0 {
            let noise = estimator
                .noise_at(t + w.noise_time_offset_s)
                .map_err(|source| RunError::estimator(PHASE, t, source))?;
            let (u, _) = estimator
                .measure(&model, q, qdot, &noise)
                .map_err(|source| RunError::estimator(PHASE, t, source))?;
            estimator
                .update(&u)
                .map_err(|source| RunError::estimator(PHASE, t, source))?;
        }
        if k == total {
            break;
        }
        rk4.try_step(
            |ts, x, dx| {
                plant
                    .derivative(x.as_slice(), &motors_off, &user, dx.as_mut_slice())
                    .map_err(|source| RunError::plant(PHASE, ts, source.into()))
            },
            t,
            h,
            &mut x,
        )?;
    }
    Ok(estimator.stored(timing.time_of(total)))
}

type Cell = Arc<OnceLock<Result<FilterState, String>>>;

/// Warm-ups shared between the scenarios and variants of one process (module doc).
/// Thread-safe; a caller that asks while another thread computes the same warm-up waits.
#[derive(Debug, Default)]
pub struct WarmupCache {
    entries: Mutex<Vec<(String, Cell)>>,
}

impl WarmupCache {
    /// An empty cache.
    pub fn new() -> Self {
        Self::default()
    }

    /// Everything the warm-up of `d` depends on.
    fn key(d: &RunDescription) -> String {
        format!(
            "{}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}",
            d.plant.source.display(),
            d.plant.initial_state,
            d.plant.settings,
            d.plant.user_torques,
            d.timing.sim_rate_hz,
            d.timing.control_rate_hz,
            d.warmup,
            d.controller.controlled,
            d.signals.reference,
            d.estimator.as_ref().map(|e| &e.settings),
            d.estimator.as_ref().map(|e| &e.noise),
            d.estimator
                .as_ref()
                .map(|e| (e.forearm_imu, e.hand_imu, e.coordinates)),
            d.plant.motor_jacobian.shape(),
            d.plant.model.nq(),
        )
    }

    /// The warm-up of `d`, computed at most once per key.
    pub fn warm_up(&self, d: &RunDescription) -> Result<FilterState, RunError> {
        let key = Self::key(d);
        let cell = {
            let mut entries = match self.entries.lock() {
                Ok(g) => g,
                Err(p) => p.into_inner(),
            };
            match entries.iter().find(|(k, _)| *k == key) {
                Some((_, c)) => c.clone(),
                None => {
                    let c = Cell::default();
                    entries.push((key, c.clone()));
                    c
                }
            }
        };
        let mut failure = None;
        let result = cell.get_or_init(|| match warm_up(d) {
            Ok(s) => Ok(s),
            Err(e) => {
                let text = e.to_string();
                failure = Some(e);
                Err(text)
            }
        });
        if let Some(e) = failure {
            return Err(e);
        }
        result.clone().map_err(|message| RunError::Setup {
            message: format!("warm-up (shared with another run): {message}"),
        })
    }
}
