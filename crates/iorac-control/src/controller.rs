//! Eq. (14): the adaptive controller `u_c = J_p^T p_hat + u_f + u_b`,
//! `p_hat_dot = -Gamma^-1 J_p xi` (explicit Euler at the control period; options in
//! [`crate::adaptation`]), and the motor command of Eq. (2) (minimum-norm `u` with
//! `J_u^T u = u_c`). A step is [`Controller::command`] (the torque, with the current
//! estimate) followed by [`Controller::adapt`] (the update for the next step), so that a
//! safety supervisor can sit between them and report limited joints to the update
//! ([`Controller::step`] does both). Real-time: neither allocates, locks or prints.

use nalgebra::{DMatrix, DVector};

use crate::adaptation::{Adaptation, AdaptationConfig};
use crate::blocks::ParameterBlock;
use crate::error::{check_finite, check_len, ControlError, Result};
use crate::feedback::Feedback;
use crate::gains::Gains;
use crate::plant::PlantModel;

/// Everything one control step computes (paper notation).
#[derive(Clone, Debug, PartialEq)]
pub struct ControlOutput {
    /// Tracking error eps = q - r (Eq. 4).
    pub eps: DVector<f64>,
    /// Its rate eps_dot = qdot - rdot.
    pub eps_dot: DVector<f64>,
    /// xi = eps_dot + K1 eps (Eq. 15a).
    pub xi: DVector<f64>,
    /// zeta = rdot - K1 eps (Eq. 15a).
    pub zeta: DVector<f64>,
    /// zeta_dot = rddot - K1 eps_dot.
    pub zeta_dot: DVector<f64>,
    /// Feed-forward J_p^T p_hat + u_f (with the estimates before the update).
    pub feedforward: DVector<f64>,
    /// Feedback term u_b (generalized).
    pub u_b: DVector<f64>,
    /// Generalized control u_c (Eq. 14a).
    pub u_c: DVector<f64>,
    /// Motor command u (Eq. 2).
    pub u: DVector<f64>,
    /// Feedback part of the motor command, `J_u (J_u^T J_u)^-1 u_b`.
    pub u_b_motor: DVector<f64>,
    /// Parameter Jacobian J_p (n_p x n_q) of this step.
    pub jp: DMatrix<f64>,
}

/// The IO-RAC controller (or a PD / SMC baseline sharing its adaptive part) over a plant.
#[derive(Clone, Debug)]
pub struct Controller<P: PlantModel> {
    plant: P,
    gains: Gains,
    feedback: Feedback,
    r_inverse: DMatrix<f64>,
    adapt: Vec<bool>,
    adaptation: Adaptation,
    /// Whether `command` succeeded since the last `adapt`.
    pending: bool,
    p_hat: DVector<f64>,
    out: ControlOutput,
    factored_input: DMatrix<f64>,
    factor_valid: bool,
    input_is_identity: bool,
    factor: DMatrix<f64>,
    solve: DVector<f64>,
}

impl<P: PlantModel> Controller<P> {
    /// Builds the controller and checks the gains (paper Appendix A) and, for SMC, its
    /// switching gains. `p_hat0` is the initial estimate; `adapt[i]` whether p_i is adapted.
    pub fn new(
        plant: P,
        gains: Gains,
        feedback: Feedback,
        p_hat0: &[f64],
        adapt: Vec<bool>,
    ) -> Result<Self> {
        let nq = plant.nq();
        let np = plant.np();
        gains.validate(nq, np)?;
        check_len("initial parameter estimate", p_hat0.len(), np)?;
        check_finite("initial parameter estimate", p_hat0)?;
        check_len("adaptation mask", adapt.len(), np)?;
        if let Feedback::SlidingMode {
            switching_gain,
            sharpness,
        } = &feedback
        {
            check_len("SMC switching gain K_S", switching_gain.len(), nq)?;
            if switching_gain.iter().any(|k| !k.is_finite() || *k < 0.0) {
                return Err(ControlError::Gain {
                    condition: "K_S >= 0",
                    detail: format!("{switching_gain:?}"),
                });
            }
            if !(sharpness.is_finite() && *sharpness > 0.0) {
                return Err(ControlError::Gain {
                    condition: "c_S > 0",
                    detail: format!("c_S = {sharpness}"),
                });
            }
        }
        let nu = plant.nu();
        let r_inverse = gains.r_inverse();
        let adaptation = Adaptation::plain(&gains.gamma_inv, &adapt);
        let z = |n: usize| DVector::zeros(n);
        Ok(Self {
            out: ControlOutput {
                eps: z(nq),
                eps_dot: z(nq),
                xi: z(nq),
                zeta: z(nq),
                zeta_dot: z(nq),
                feedforward: z(nq),
                u_b: z(nq),
                u_c: z(nq),
                u: z(nu),
                u_b_motor: z(nu),
                jp: DMatrix::zeros(np, nq),
            },
            plant,
            gains,
            feedback,
            r_inverse,
            adapt,
            adaptation,
            pending: false,
            p_hat: DVector::from_column_slice(p_hat0),
            factored_input: DMatrix::zeros(nu, nq),
            factor_valid: false,
            input_is_identity: false,
            factor: DMatrix::zeros(nq, nq),
            solve: z(nq),
        })
    }

    /// Replaces the paper's update law by the options `config` ([`crate::adaptation`]) for
    /// the plant's parameter `blocks` of the controller's `model` (the plant view's
    /// [`crate::TreePlant::blocks`] and [`crate::TreePlant::model`]). The current estimate
    /// is projected onto the sets of projected blocks. Errors say which option is invalid.
    pub fn with_adaptation(
        mut self,
        model: &iorac_dynamics::Model,
        blocks: &[ParameterBlock],
        config: AdaptationConfig,
    ) -> Result<Self> {
        let np = self.plant.np();
        let total: usize = blocks.iter().map(|b| b.len()).sum();
        check_len("parameters of the adaptation blocks", total, np)?;
        let mut p = self.p_hat.as_slice().to_vec();
        self.adaptation = Adaptation::new(
            model,
            blocks,
            &self.gains.gamma_inv,
            &self.adapt,
            &mut p,
            self.plant.nq(),
            config,
        )?;
        self.p_hat.copy_from_slice(&p);
        Ok(self)
    }

    /// The parameter update and its counters.
    pub fn adaptation(&self) -> &Adaptation {
        &self.adaptation
    }
    /// The parameter update, mutably (e.g. [`Adaptation::refresh_geometry`]).
    pub fn adaptation_mut(&mut self) -> &mut Adaptation {
        &mut self.adaptation
    }

    /// One control instant at time `t`: measured `(q, qdot)`, reference `(r, rdot, rddot)`;
    /// `period` is the adaptation step (the control period). Order: the torque uses the
    /// current estimates, then the estimates are updated for the next step
    /// ([`Controller::command`] then [`Controller::adapt`] with nothing limited).
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &mut self,
        t: f64,
        q: &[f64],
        qdot: &[f64],
        r: &[f64],
        rdot: &[f64],
        rddot: &[f64],
        period: f64,
    ) -> Result<&ControlOutput> {
        check_period(period)?;
        self.command(t, q, qdot, r, rdot, rddot)?;
        self.adapt(period, None)?;
        Ok(&self.out)
    }

    /// The torque of one control instant (Eq. 14a, Eq. 2) with the current estimate; no
    /// update. Follow it with [`Controller::adapt`].
    pub fn command(
        &mut self,
        t: f64,
        q: &[f64],
        qdot: &[f64],
        r: &[f64],
        rdot: &[f64],
        rddot: &[f64],
    ) -> Result<&ControlOutput> {
        self.pending = false;
        let nq = self.plant.nq();
        for (what, v) in [
            ("q", q),
            ("qdot", qdot),
            ("r", r),
            ("rdot", rdot),
            ("rddot", rddot),
        ] {
            check_len(what, v.len(), nq)?;
            check_finite(what, v)?;
        }
        if !t.is_finite() {
            return Err(ControlError::NonFinite {
                what: "t",
                index: 0,
                value: t,
            });
        }
        let o = &mut self.out;
        for i in 0..nq {
            o.eps[i] = q[i] - r[i];
            o.eps_dot[i] = qdot[i] - rdot[i];
        }
        let k1 = &self.gains.k1;
        o.xi.copy_from(&o.eps_dot);
        o.xi.gemv(1.0, k1, &o.eps, 1.0);
        o.zeta.copy_from_slice(rdot);
        o.zeta.gemv(-1.0, k1, &o.eps, 1.0);
        o.zeta_dot.copy_from_slice(rddot);
        o.zeta_dot.gemv(-1.0, k1, &o.eps_dot, 1.0);
        self.plant.evaluate(
            t,
            q,
            qdot,
            o.zeta.as_slice(),
            o.zeta_dot.as_slice(),
            self.p_hat.as_slice(),
            &mut o.feedforward,
            &mut o.jp,
        )?;
        self.feedback.apply(
            self.gains.c1,
            &self.r_inverse,
            &self.gains.k2,
            &o.xi,
            &mut o.u_b,
        );
        o.u_c.copy_from(&o.feedforward);
        o.u_c += &o.u_b;
        // Eq. (2): u = J_u (J_u^T J_u)^-1 u_c. The Cholesky factor of J_u^T J_u is kept while
        // J_u does not change (a constant J_u is factorised once; J_u = I needs no solve).
        let ju = self.plant.input_jacobian();
        let constant = self.plant.input_jacobian_is_constant();
        if !self.factor_valid || (!constant && ju != &self.factored_input) {
            self.factored_input.copy_from(ju);
            ju.tr_mul_to(ju, &mut self.factor);
            if iorac_dynamics::cholesky_in_place(&mut self.factor).is_err() {
                self.factor_valid = false;
                return Err(ControlError::InputRank { nq });
            }
            self.factor_valid = true;
            self.input_is_identity = ju.is_square()
                && (0..nq).all(|i| (0..nq).all(|j| ju[(i, j)] == if i == j { 1.0 } else { 0.0 }));
        }
        if self.input_is_identity {
            o.u.copy_from(&o.u_c);
            o.u_b_motor.copy_from(&o.u_b);
        } else {
            for (src, dst) in [(&o.u_c, &mut o.u), (&o.u_b, &mut o.u_b_motor)] {
                self.solve.copy_from(src);
                iorac_dynamics::cholesky_solve_in_place(&self.factor, &mut self.solve);
                dst.gemv(1.0, ju, &self.solve, 0.0);
            }
        }
        check_finite("commanded torque", o.u.as_slice())?;
        self.pending = true;
        Ok(&self.out)
    }

    /// The update of the estimate for the next step (Eq. 14b and the options of
    /// [`crate::adaptation`]) from the last [`Controller::command`]; `limited[i]` says
    /// whether coordinate i's command was limited by a supervisor (anti-windup), `None` if
    /// nothing was. Errors if no command preceded it.
    pub fn adapt(&mut self, period: f64, limited: Option<&[bool]>) -> Result<()> {
        check_period(period)?;
        if !self.pending {
            return Err(ControlError::Sequence(
                "adapt() needs a successful command() since the last adapt()",
            ));
        }
        if let Some(l) = limited {
            check_len("limited-coordinate mask", l.len(), self.plant.nq())?;
        }
        self.pending = false;
        self.adaptation
            .update(&mut self.p_hat, &self.out.jp, &self.out.xi, period, limited);
        Ok(())
    }

    /// Current parameter estimate.
    pub fn p_hat(&self) -> &DVector<f64> {
        &self.p_hat
    }
    /// Overwrites the parameter estimate. It is not projected: with a projection law the next
    /// update projects it, and a natural-law block skips its steps until its pseudo-inertia is
    /// positive definite again.
    pub fn set_p_hat(&mut self, p: &[f64]) -> Result<()> {
        check_len("parameter estimate", p.len(), self.p_hat.len())?;
        check_finite("parameter estimate", p)?;
        self.p_hat.copy_from_slice(p);
        Ok(())
    }
    /// The last step's outputs.
    pub fn output(&self) -> &ControlOutput {
        &self.out
    }
    /// The gains.
    pub fn gains(&self) -> &Gains {
        &self.gains
    }
    /// The feedback variant.
    pub fn feedback(&self) -> &Feedback {
        &self.feedback
    }
    /// The plant view.
    pub fn plant(&self) -> &P {
        &self.plant
    }
    /// The plant view, mutably (e.g. to update state-dependent kinematics).
    pub fn plant_mut(&mut self) -> &mut P {
        &mut self.plant
    }
    /// R^-1 = J_w^T J_w + K2.
    pub fn r_inverse(&self) -> &DMatrix<f64> {
        &self.r_inverse
    }
}

fn check_period(period: f64) -> Result<()> {
    if period.is_finite() && period >= 0.0 {
        Ok(())
    } else {
        Err(ControlError::NonFinite {
            what: "control period",
            index: 0,
            value: period,
        })
    }
}

impl Controller<crate::plant::TreePlant> {
    /// Recomputes the geometry-dependent set constraints (paper-body centre-of-mass boxes)
    /// after the plant view's frames moved ([`crate::TreePlant::set_frame_placement`]); no
    /// allocation.
    pub fn refresh_set_geometry(&mut self) -> Result<()> {
        self.adaptation.refresh_geometry(self.plant.model())
    }
}

impl Controller<crate::any_plant::AnyPlant> {
    /// Recomputes the geometry-dependent set constraints after the tree model under the
    /// plant view moved (a tree plant's model, or a reduced plant's full model); no
    /// allocation.
    pub fn refresh_set_geometry(&mut self) -> Result<()> {
        self.adaptation.refresh_geometry(self.plant.tree().model())
    }
}

impl Controller<crate::reduced::ReducedPlant> {
    /// Recomputes the geometry-dependent set constraints after the full plant view's frames
    /// moved; no allocation.
    pub fn refresh_set_geometry(&mut self) -> Result<()> {
        self.adaptation.refresh_geometry(self.plant.full().model())
    }
}
