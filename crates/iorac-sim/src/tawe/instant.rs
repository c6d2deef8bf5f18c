//! est. §1.9-1.11, spec tawe.md §12.3: one control instant of the TAWE controller. With
//! identified kinematics the WKI filter is stepped first with the IMU measurement; the
//! controller's state is then the filter's wrist angles (`q_hat1 = [kappa_3, kappa_1,
//! kappa_2]`), the wrist rates from the hand IMU's body rate through the Euler-rate matrix,
//! and the encoders' exoskeleton joints; the filter's `d0`, `d1`, `mu0` and `c_w` (or `Δt`,
//! D3) go into the controller's model; then the IO-RAC step. With known kinematics the
//! controller's state is the true state.
//!
//! Allocation-free, including the in-place update of the controller model's wrist geometry
//! (see [`super::control`]).

use iorac_estimation::wki::{WkiError, WkiFilter, WkiInput, WristGeometry};
use nalgebra::Vector3;

use super::control::{ControlSideError, TaweController};
use super::plant::WristCoordinates;
use super::scenario::CouplingSource;

/// Errors of a control instant.
#[derive(Debug, thiserror::Error)]
pub enum InstantError {
    /// The filter failed.
    #[error("WKI filter: {0}")]
    Filter(#[from] WkiError),
    /// The controller failed.
    #[error(transparent)]
    Control(#[from] ControlSideError),
}

/// The controller with its (optional) filter and the state it last used.
#[derive(Clone, Debug)]
pub struct ControlInstant {
    controller: TaweController,
    filter: Option<WkiFilter>,
    coupling: CouplingSource,
    filter_step: f64,
    wrist: WristCoordinates,
    q_ctrl: Vec<f64>,
    q_hat: [f64; 3],
    qdot_hat: [f64; 3],
}

/// A measurement of the hand IMU for the filter.
#[derive(Clone, Copy, Debug)]
pub struct ImuSample<'a> {
    /// The filter input `u = [q_AB; d_AB]`.
    pub input: &'a WkiInput,
    /// The hand IMU's angular velocity in its own frame (rad/s).
    pub body_rate: &'a Vector3<f64>,
}

impl ControlInstant {
    /// Known kinematics: no filter.
    pub fn known(controller: TaweController) -> Self {
        Self::new(controller, None, CouplingSource::Estimate, 0.0)
    }

    /// Identified kinematics with the filter `filter`; `coupling` selects the `c_w` of the
    /// SP row, `filter_step` is `Δt` (for [`CouplingSource::FilterStep`]).
    pub fn identified(
        controller: TaweController,
        filter: WkiFilter,
        coupling: CouplingSource,
        filter_step: f64,
    ) -> Self {
        Self::new(controller, Some(filter), coupling, filter_step)
    }

    fn new(
        controller: TaweController,
        filter: Option<WkiFilter>,
        coupling: CouplingSource,
        filter_step: f64,
    ) -> Self {
        let wrist = controller.wrist();
        let n = controller.model().nq();
        Self {
            controller,
            filter,
            coupling,
            filter_step,
            wrist,
            q_ctrl: vec![0.0; n],
            q_hat: [0.0; 3],
            qdot_hat: [0.0; 3],
        }
    }

    /// The `c_w` the controller's SP row uses with the current filter state.
    pub fn coupling_value(&self) -> Option<f64> {
        self.filter.as_ref().map(|f| match self.coupling {
            CouplingSource::Estimate => f.c_w(),
            CouplingSource::FilterStep => self.filter_step,
        })
    }

    /// One control instant at run time `t` with the true plant state `(q, qdot)` (model
    /// order; the controller reads only the exoskeleton joints of it, plus the wrist with
    /// known kinematics), the IMU sample (identified kinematics), the reference and the
    /// control period. Returns the servo torques (u3, u4).
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &mut self,
        t: f64,
        q: &[f64],
        qdot: &[f64],
        imu: Option<ImuSample<'_>>,
        r: &[f64],
        rdot: &[f64],
        rddot: &[f64],
        period: f64,
    ) -> Result<[f64; 2], InstantError> {
        let w = self.wrist;
        self.q_ctrl.copy_from_slice(q);
        match (self.filter.as_mut(), imu) {
            (Some(f), Some(imu)) => {
                f.step(imu.input)?;
                let angles = f.wrist_angles();
                let rates = f.wrist_rates(imu.body_rate)?;
                self.q_hat = [angles[0], angles[1], angles[2]];
                self.qdot_hat = [rates[0], rates[1], rates[2]];
                self.q_ctrl[w.rud] = self.q_hat[0];
                self.q_ctrl[w.fe] = self.q_hat[1];
                self.q_ctrl[w.sp] = self.q_hat[2];
                let c_w = match self.coupling {
                    CouplingSource::Estimate => f.c_w(),
                    CouplingSource::FilterStep => self.filter_step,
                };
                self.controller.set_coupling(c_w);
                let g = WristGeometry {
                    mu0: f.mu0(),
                    d0: f.d0(),
                    d1: f.d1(),
                };
                self.controller.set_geometry(&g)?;
            }
            _ => {
                self.q_hat = [q[w.rud], q[w.fe], q[w.sp]];
                self.qdot_hat = [qdot[w.rud], qdot[w.fe], qdot[w.sp]];
            }
        }
        Ok(self.controller.step(
            t,
            &self.q_ctrl,
            [self.qdot_hat[0], self.qdot_hat[1]],
            r,
            rdot,
            rddot,
            period,
            Some(qdot),
        )?)
    }

    /// The wrist angles the controller used last, [RUD, FE, SP].
    pub fn wrist_angles(&self) -> [f64; 3] {
        self.q_hat
    }
    /// The wrist rates the controller used last, [RUD, FE, SP].
    pub fn wrist_rates(&self) -> [f64; 3] {
        self.qdot_hat
    }
    /// The controller.
    pub fn controller(&self) -> &TaweController {
        &self.controller
    }
    /// The controller, mutably (e.g. to set a geometry directly).
    pub fn controller_mut(&mut self) -> &mut TaweController {
        &mut self.controller
    }
    /// The filter (identified kinematics).
    pub fn filter(&self) -> Option<&WkiFilter> {
        self.filter.as_ref()
    }
}
