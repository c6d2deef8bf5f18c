//! Gains of IO-RAC and their checks against the stability proof (paper Eq. 15a, Appendix A):
//! K1, K2, Gamma symmetric positive definite; c1 >= 2; c2 in (0, 2]; K2 - K4/c1 > 0 with
//! K4 = K3 K1^-1 / 2.

use nalgebra::DMatrix;

use crate::error::{ControlError, Result};
use crate::linalg::{is_spd, symmetric_check};

/// Controller gains (paper notation).
#[derive(Clone, Debug, PartialEq)]
pub struct Gains {
    /// K1 (n_q x n_q): ratio of position to velocity error in xi = eps_dot + K1 eps.
    pub k1: DMatrix<f64>,
    /// K2 (n_q x n_q): fixed part of R^-1 = J_w^T J_w + K2.
    pub k2: DMatrix<f64>,
    /// K3 (n_q x n_q): position weight of the Lyapunov function, Eq. (17).
    pub k3: DMatrix<f64>,
    /// c1: scale of the feedback term u_b = -c1 R^-1 xi.
    pub c1: f64,
    /// c2: disturbance-attenuation weight of the cost, Eq. (18).
    pub c2: f64,
    /// J_w (n_w x n_q): disturbance input Jacobian used as a design matrix.
    pub jw: DMatrix<f64>,
    /// Gamma^-1 (n_p x n_p): adaptation gain of Eq. (14b).
    pub gamma_inv: DMatrix<f64>,
}

impl Gains {
    /// K4 = K3 K1^-1 / 2 (Appendix A, case 2; equals I/2 when K1 = K3).
    pub fn k4(&self) -> Option<DMatrix<f64>> {
        self.k1
            .clone()
            .try_inverse()
            .map(|k1i| &self.k3 * k1i * 0.5)
    }

    /// R^-1 = J_w^T J_w + K2.
    pub fn r_inverse(&self) -> DMatrix<f64> {
        self.jw.transpose() * &self.jw + &self.k2
    }

    /// Checks every condition of the proof; the error names the violated one.
    pub fn validate(&self, nq: usize, np: usize) -> Result<()> {
        let dim = |what: &'static str, m: &DMatrix<f64>, r: usize, c: usize| -> Result<()> {
            if m.nrows() == r && m.ncols() == c {
                Ok(())
            } else {
                Err(ControlError::Dimension {
                    what,
                    expected: format!("{r}x{c}"),
                    got: format!("{}x{}", m.nrows(), m.ncols()),
                })
            }
        };
        dim("K1", &self.k1, nq, nq)?;
        dim("K2", &self.k2, nq, nq)?;
        dim("K3", &self.k3, nq, nq)?;
        dim("Gamma^-1", &self.gamma_inv, np, np)?;
        if self.jw.ncols() != nq {
            return Err(ControlError::Dimension {
                what: "J_w columns",
                expected: nq.to_string(),
                got: self.jw.ncols().to_string(),
            });
        }
        let spd = |m: &DMatrix<f64>, condition: &'static str| -> Result<()> {
            if is_spd(m) {
                Ok(())
            } else {
                let (e, a) = symmetric_check(m);
                Err(ControlError::Gain {
                    condition,
                    detail: format!("smallest eigenvalue {e:.4e}, asymmetry {a:.1e}"),
                })
            }
        };
        spd(&self.k1, "K1 symmetric positive definite")?;
        spd(&self.k2, "K2 symmetric positive definite")?;
        spd(&self.k3, "K3 symmetric positive definite")?;
        if np > 0 {
            spd(&self.gamma_inv, "Gamma symmetric positive definite")?;
        }
        if !(self.c1.is_finite() && self.c1 >= 2.0) {
            return Err(ControlError::Gain {
                condition: "c1 >= 2",
                detail: format!("c1 = {}", self.c1),
            });
        }
        if !(self.c2.is_finite() && self.c2 > 0.0 && self.c2 <= 2.0) {
            return Err(ControlError::Gain {
                condition: "c2 in (0, 2]",
                detail: format!("c2 = {}", self.c2),
            });
        }
        if self.jw.iter().any(|x| !x.is_finite()) {
            return Err(ControlError::Gain {
                condition: "J_w finite",
                detail: "J_w holds NaN or infinity".into(),
            });
        }
        let k4 = self.k4().ok_or(ControlError::Gain {
            condition: "K1 invertible",
            detail: "K1 is singular".into(),
        })?;
        if (&k4 - k4.transpose()).norm() > 1e-12 * k4.norm() {
            return Err(ControlError::Gain {
                condition: "K4 = K3 K1^-1 / 2 symmetric (K1 = K3, or diagonal K1 and K3)",
                detail: "K3 K1^-1 is not symmetric".into(),
            });
        }
        let margin = &self.k2 - k4 / self.c1;
        if !is_spd(&((&margin + margin.transpose()) * 0.5)) {
            let (e, _) = symmetric_check(&margin);
            return Err(ControlError::Gain {
                condition: "K2 - K4/c1 > 0",
                detail: format!("smallest eigenvalue {e:.4e}"),
            });
        }
        Ok(())
    }
}
