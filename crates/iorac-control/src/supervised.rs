//! One supervised control period (paper Eq. 14 behind the safety supervisor): the
//! supervisor checks the measurement, the controller computes its command with the current
//! estimate, the supervisor limits it (or applies the safe state) and the estimate is updated
//! with the supervisor's limited coordinates (anti-windup, [`crate::adaptation`]). A fault or
//! a controller error never aborts: the period ends in the safe state and is counted.

use crate::controller::Controller;
use crate::error::{check_len, Result};
use crate::plant::PlantModel;
use crate::supervisor::{Measurement, Supervisor, SupervisorStatus};

/// The reference of one control period (n_q each).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reference<'a> {
    /// r.
    pub r: &'a [f64],
    /// r_dot.
    pub rdot: &'a [f64],
    /// r_ddot.
    pub rddot: &'a [f64],
}

/// One period: `measurement` and `reference` in, the applied torque (one per actuator
/// channel = controller input) into `torque`; `period` is the adaptation step. Errors only
/// when sizes do not match or `period` is invalid; faults end in the safe state instead.
/// Allocation-free.
pub fn supervised_step<'s, P: PlantModel>(
    controller: &mut Controller<P>,
    supervisor: &'s mut Supervisor,
    measurement: &Measurement,
    reference: &Reference,
    period: f64,
    torque: &mut [f64],
) -> Result<&'s SupervisorStatus> {
    check_len(
        "supervisor channels (one per controller input)",
        supervisor.channels(),
        controller.plant().nu(),
    )?;
    if !(period.is_finite() && period >= 0.0) {
        return Err(crate::error::ControlError::NonFinite {
            what: "control period",
            index: 0,
            value: period,
        });
    }
    let run = supervisor.admit(measurement)?;
    let mut commanded = false;
    if run {
        match controller.command(
            measurement.t,
            measurement.q,
            measurement.qdot,
            reference.r,
            reference.rdot,
            reference.rddot,
        ) {
            Ok(out) => {
                supervisor.actuate(Some(out.u.as_slice()), period, torque)?;
                commanded = true;
            }
            Err(_) => {
                supervisor.actuate(None, period, torque)?;
            }
        }
    } else {
        supervisor.actuate(None, period, torque)?;
    }
    if commanded && !supervisor.status().is_safe_state() {
        controller.adapt(period, Some(supervisor.status().limited_coordinates()))?;
    }
    Ok(supervisor.status())
}
