//! docs/experiments.md#common: classical fixed-step fourth-order Runge-Kutta (RK4) for `ẋ = f(t, x)`,
//! with a preallocated workspace so that a step allocates nothing.
//!
//! One step from `(t, x)` with step `h`:
//! `k1 = f(t, x)`, `k2 = f(t + h/2, x + h/2 k1)`, `k3 = f(t + h/2, x + h/2 k2)`,
//! `k4 = f(t + h, x + h k3)`, `x ← x + h/6 (k1 + 2 k2 + 2 k3 + k4)`.
//!
//! **Inputs are held over the step** (docs/experiments.md#common): the caller evaluates its inputs
//! (motor command, disturbance, tremor) once at `t`, and the closure captures them, so all
//! four stages see the same input. Only the state and the stage time change between stages.

use nalgebra::DVector;

use crate::error::{SimError, SimResult};

/// Workspace of the RK4 integrator for a state of fixed dimension: the four stage
/// derivatives and the stage state, allocated once.
#[derive(Debug, Clone)]
pub struct Rk4 {
    k1: DVector<f64>,
    k2: DVector<f64>,
    k3: DVector<f64>,
    k4: DVector<f64>,
    stage: DVector<f64>,
}

impl Rk4 {
    /// Workspace for states of dimension `dim`.
    pub fn new(dim: usize) -> Self {
        Self {
            k1: DVector::zeros(dim),
            k2: DVector::zeros(dim),
            k3: DVector::zeros(dim),
            k4: DVector::zeros(dim),
            stage: DVector::zeros(dim),
        }
    }

    /// State dimension this workspace was made for.
    pub fn dim(&self) -> usize {
        self.stage.len()
    }

    /// Derivative `k1 = f(t, x)` of the last step (zero before the first step).
    pub fn last_derivative(&self) -> &DVector<f64> {
        &self.k1
    }

    /// Advance `x` in place from `t` to `t + h` with an infallible right-hand side
    /// `f(t, x, ẋ_out)` that writes `ẋ` into its third argument. Allocates nothing.
    ///
    /// Errors: `x` of the wrong dimension, or `h` / `t` not finite.
    pub fn step<F>(&mut self, mut f: F, t: f64, h: f64, x: &mut DVector<f64>) -> SimResult<()>
    where
        F: FnMut(f64, &DVector<f64>, &mut DVector<f64>),
    {
        self.try_step(
            |t, x, dx| {
                f(t, x, dx);
                Ok::<(), SimError>(())
            },
            t,
            h,
            x,
        )
    }

    /// Advance `x` in place from `t` to `t + h` with a fallible right-hand side
    /// `f(t, x, ẋ_out) -> Result<(), E>`. The first stage error is returned and `x` is
    /// left unchanged. Allocates nothing.
    ///
    /// Errors: `x` of the wrong dimension, `h` / `t` not finite (as `E::from(SimError)`),
    /// or the error of `f`.
    pub fn try_step<F, E>(
        &mut self,
        mut f: F,
        t: f64,
        h: f64,
        x: &mut DVector<f64>,
    ) -> Result<(), E>
    where
        F: FnMut(f64, &DVector<f64>, &mut DVector<f64>) -> Result<(), E>,
        E: From<SimError>,
    {
        if x.len() != self.dim() {
            return Err(SimError::DimensionMismatch {
                context: "Rk4::step",
                what: "state",
                expected: self.dim(),
                actual: x.len(),
            }
            .into());
        }
        if !h.is_finite() || !t.is_finite() {
            return Err(SimError::InvalidParameter {
                context: "Rk4::step",
                name: if h.is_finite() { "time t" } else { "step h" },
                value: if h.is_finite() { t } else { h }.to_string(),
                allowed: "finite values",
            }
            .into());
        }
        let half = 0.5 * h;

        f(t, x, &mut self.k1)?;

        self.stage.copy_from(x);
        self.stage.axpy(half, &self.k1, 1.0);
        f(t + half, &self.stage, &mut self.k2)?;

        self.stage.copy_from(x);
        self.stage.axpy(half, &self.k2, 1.0);
        f(t + half, &self.stage, &mut self.k3)?;

        self.stage.copy_from(x);
        self.stage.axpy(h, &self.k3, 1.0);
        f(t + h, &self.stage, &mut self.k4)?;

        let sixth = h / 6.0;
        let third = h / 3.0;
        x.axpy(sixth, &self.k1, 1.0);
        x.axpy(third, &self.k2, 1.0);
        x.axpy(third, &self.k3, 1.0);
        x.axpy(sixth, &self.k4, 1.0);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_for_cubic_time_polynomials() {
        // For ẋ = p(t) RK4 is Simpson's rule, exact for deg p <= 3:
        // ẋ = 4 t³ - 3 t² + 2 t - 1, x = t⁴ - t³ + t² - t.
        let exact = |t: f64| t.powi(4) - t.powi(3) + t * t - t;
        let mut rk = Rk4::new(1);
        let mut x = DVector::from_element(1, exact(0.3));
        let h = 0.25;
        let mut t = 0.3;
        for _ in 0..8 {
            rk.step(
                |t, _x, dx| dx[0] = 4.0 * t.powi(3) - 3.0 * t * t + 2.0 * t - 1.0,
                t,
                h,
                &mut x,
            )
            .expect("step");
            t += h;
        }
        assert!((x[0] - exact(t)).abs() < 1e-13, "{} vs {}", x[0], exact(t));
    }

    #[test]
    fn fourth_order_convergence_on_the_harmonic_oscillator() {
        // ẍ = -ω² x, error at T after n steps; halving h divides the error by ~16.
        let omega = 3.0;
        let run = |n: usize| {
            let mut rk = Rk4::new(2);
            let mut x = DVector::from_vec(vec![1.0, 0.0]);
            let h = 2.0 / n as f64;
            for i in 0..n {
                rk.step(
                    |_t, x, dx| {
                        dx[0] = x[1];
                        dx[1] = -omega * omega * x[0];
                    },
                    i as f64 * h,
                    h,
                    &mut x,
                )
                .expect("step");
            }
            let exact = [(omega * 2.0).cos(), -omega * (omega * 2.0).sin()];
            ((x[0] - exact[0]).powi(2) + (x[1] - exact[1]).powi(2)).sqrt()
        };
        let (e1, e2, e3) = (run(100), run(200), run(400));
        let order12 = (e1 / e2).log2();
        let order23 = (e2 / e3).log2();
        assert!((order12 - 4.0).abs() < 0.15, "order {order12}");
        assert!((order23 - 4.0).abs() < 0.1, "order {order23}");
    }

    #[test]
    fn one_step_of_exponential_decay_matches_the_rk4_polynomial() {
        // For ẋ = λx one RK4 step multiplies by 1 + z + z²/2 + z³/6 + z⁴/24, z = λh.
        let lambda = -1.7;
        let h = 0.1;
        let z: f64 = lambda * h;
        let factor = 1.0 + z + z * z / 2.0 + z.powi(3) / 6.0 + z.powi(4) / 24.0;
        let mut rk = Rk4::new(1);
        let mut x = DVector::from_element(1, 2.0);
        rk.step(|_t, x, dx| dx[0] = lambda * x[0], 0.0, h, &mut x)
            .expect("step");
        assert!((x[0] - 2.0 * factor).abs() < 1e-15);
        assert!((rk.last_derivative()[0] - lambda * 2.0).abs() < 1e-15);
    }

    #[test]
    fn stage_times_and_held_input() {
        // Record the stage times; the input captured by the closure is the same at all four.
        let mut times = Vec::new();
        let input = 0.7;
        let mut rk = Rk4::new(1);
        let mut x = DVector::zeros(1);
        rk.step(
            |t, _x, dx| {
                times.push(t);
                dx[0] = input;
            },
            1.0,
            0.002,
            &mut x,
        )
        .expect("step");
        assert_eq!(times, vec![1.0, 1.0 + 0.001, 1.0 + 0.001, 1.0 + 0.002]);
        assert!((x[0] - 0.7 * 0.002).abs() < 1e-18);
    }

    #[test]
    fn errors_leave_the_state_unchanged() {
        let mut rk = Rk4::new(2);
        let mut wrong = DVector::zeros(3);
        assert!(matches!(
            rk.step(|_, _, _| {}, 0.0, 0.1, &mut wrong),
            Err(SimError::DimensionMismatch { .. })
        ));
        let mut x = DVector::from_vec(vec![1.0, 2.0]);
        assert!(rk.step(|_, _, _| {}, 0.0, f64::NAN, &mut x).is_err());
        #[derive(Debug)]
        enum StageError {
            Sim(SimError),
            Model,
        }
        impl From<SimError> for StageError {
            fn from(e: SimError) -> Self {
                StageError::Sim(e)
            }
        }
        let mut calls = 0;
        let result: Result<(), StageError> = rk.try_step(
            |t, _x, dx| {
                calls += 1;
                dx.fill(1.0);
                if t > 0.0 {
                    Err(StageError::Model)
                } else {
                    Ok(())
                }
            },
            0.0,
            0.1,
            &mut x,
        );
        assert!(matches!(result, Err(StageError::Model)));
        let wrong_dim: Result<(), StageError> = rk.try_step(|_, _, _| Ok(()), 0.0, 0.1, &mut wrong);
        assert!(matches!(
            wrong_dim,
            Err(StageError::Sim(SimError::DimensionMismatch { .. }))
        ));
        assert_eq!(calls, 2);
        assert_eq!(x.as_slice(), &[1.0, 2.0]);
    }
}
