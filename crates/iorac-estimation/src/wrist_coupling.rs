//! Supplement Eq. 25 as a joint-space constraint: the supination-pronation coupling of the
//! human wrist identified by the wrist-identification filter,
//! `phi(q) = -mu_y(kappa) + c_w sin(theta_FE / 2) sin(theta_RUD / 2)`, with
//! `mu_y = cos a sin b cos g + sin a cos b sin g` (`a, b, g` the half FE, SP, RUD angles),
//! its exact gradient and gradient rate. With an estimator, the controller replaces the
//! model's own coupling row by this function with the filter's `c_w` (or the filter step,
//! departure EST-D3; see docs/departures.md).
//!
//! `c_w` changes at every control instant; it is held in an atomic cell shared between the
//! constraint set and the control stage ([`CouplingGain`]), so updating it neither allocates
//! nor locks.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use iorac_dynamics::JointSpaceFunction;

/// A shared, lock-free `f64` cell holding the coupling parameter `c_w`.
#[derive(Clone, Debug, Default)]
pub struct CouplingGain(Arc<AtomicU64>);

impl CouplingGain {
    /// A cell holding `value`.
    pub fn new(value: f64) -> Self {
        Self(Arc::new(AtomicU64::new(value.to_bits())))
    }
    /// The current value.
    pub fn get(&self) -> f64 {
        f64::from_bits(self.0.load(Ordering::Relaxed))
    }
    /// Sets the value (seen by every clone).
    pub fn set(&self, value: f64) {
        self.0.store(value.to_bits(), Ordering::Relaxed);
    }
}

/// Supplement Eq. 25 on the model coordinates `[rud, sp, fe]` (indices into `q`).
#[derive(Clone, Debug)]
pub struct IdentifiedSpCoupling {
    coordinates: [usize; 3],
    gain: CouplingGain,
}

/// Half angles `(a, b, g)` = (FE, SP, RUD) / 2 and their sines and cosines.
struct Half {
    sa: f64,
    ca: f64,
    sb: f64,
    cb: f64,
    sg: f64,
    cg: f64,
}

impl IdentifiedSpCoupling {
    /// The coupling on the coordinates `rud`, `sp`, `fe` with the shared gain `gain`.
    pub fn new(rud: usize, sp: usize, fe: usize, gain: CouplingGain) -> Self {
        Self {
            coordinates: [rud, sp, fe],
            gain,
        }
    }

    /// The gain cell.
    pub fn gain(&self) -> &CouplingGain {
        &self.gain
    }

    fn half(&self, q: &[f64]) -> Half {
        let [rud, sp, fe] = self.coordinates;
        let (sa, ca) = (0.5 * q[fe]).sin_cos();
        let (sb, cb) = (0.5 * q[sp]).sin_cos();
        let (sg, cg) = (0.5 * q[rud]).sin_cos();
        Half {
            sa,
            ca,
            sb,
            cb,
            sg,
            cg,
        }
    }

    /// Gradient with respect to the half angles `(a, b, g)`.
    fn half_gradient(&self, h: &Half) -> [f64; 3] {
        let c = self.gain.get();
        [
            h.sa * h.sb * h.cg - h.ca * h.cb * h.sg + c * h.ca * h.sg,
            -h.ca * h.cb * h.cg + h.sa * h.sb * h.sg,
            h.ca * h.sb * h.sg - h.sa * h.cb * h.cg + c * h.sa * h.cg,
        ]
    }

    /// Hessian with respect to the half angles `(a, b, g)`.
    fn half_hessian(&self, h: &Half) -> [[f64; 3]; 3] {
        let c = self.gain.get();
        let aa = h.ca * h.sb * h.cg + h.sa * h.cb * h.sg - c * h.sa * h.sg;
        let ab = h.sa * h.cb * h.cg + h.ca * h.sb * h.sg;
        let ag = -h.sa * h.sb * h.sg - h.ca * h.cb * h.cg + c * h.ca * h.cg;
        let bb = h.ca * h.sb * h.cg + h.sa * h.cb * h.sg;
        let bg = h.ca * h.cb * h.sg + h.sa * h.sb * h.cg;
        let gg = aa;
        [[aa, ab, ag], [ab, bb, bg], [ag, bg, gg]]
    }

    /// Position of model coordinate `k` among the half angles (a = FE, b = SP, g = RUD).
    fn slot(&self, k: usize) -> Option<usize> {
        let [rud, sp, fe] = self.coordinates;
        if k == fe {
            Some(0)
        } else if k == sp {
            Some(1)
        } else if k == rud {
            Some(2)
        } else {
            None
        }
    }
}

impl JointSpaceFunction for IdentifiedSpCoupling {
    fn coordinates(&self) -> &[usize] {
        &self.coordinates
    }
    fn value(&self, q: &[f64]) -> f64 {
        let h = self.half(q);
        -(h.ca * h.sb * h.cg + h.sa * h.cb * h.sg) + self.gain.get() * h.sa * h.sg
    }
    fn partial(&self, q: &[f64], k: usize) -> f64 {
        match self.slot(k) {
            Some(i) => 0.5 * self.half_gradient(&self.half(q))[i],
            None => 0.0,
        }
    }
    fn partial_rate(&self, q: &[f64], qdot: &[f64], k: usize) -> f64 {
        let Some(i) = self.slot(k) else {
            return 0.0;
        };
        let hess = self.half_hessian(&self.half(q));
        let [rud, sp, fe] = self.coordinates;
        let rates = [qdot[fe], qdot[sp], qdot[rud]];
        0.25 * (0..3).map(|j| hess[i][j] * rates[j]).sum::<f64>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wki::{sp_constraint, sp_constraint_gradient};
    use nalgebra::Vector3;

    fn coupling(c: f64) -> IdentifiedSpCoupling {
        // model order rud, sp, fe
        IdentifiedSpCoupling::new(0, 1, 2, CouplingGain::new(c))
    }

    #[test]
    fn value_and_gradient_match_the_filter_model() {
        let f = coupling(0.37);
        for (rud, sp, fe) in [(0.2, 0.01, -0.4), (-0.3, 0.05, 0.6), (0.0, 0.0, 0.0)] {
            let q = [rud, sp, fe, 0.0];
            let kappa = Vector3::new(fe, sp, rud);
            assert!((f.value(&q) - sp_constraint(&kappa, 0.37)).abs() < 1e-16);
            let g = sp_constraint_gradient(&kappa, 0.37);
            assert!((f.partial(&q, 2) - g[0]).abs() < 1e-16);
            assert!((f.partial(&q, 1) - g[1]).abs() < 1e-16);
            assert!((f.partial(&q, 0) - g[2]).abs() < 1e-16);
            assert_eq!(f.partial(&q, 3), 0.0);
        }
    }

    #[test]
    fn gradient_rate_matches_central_differences() {
        let f = coupling(0.52);
        let q = [0.25, -0.03, 0.41];
        let qd = [0.7, -0.2, 1.3];
        let h = 1e-6;
        for k in 0..3 {
            let plus: Vec<f64> = (0..3).map(|i| q[i] + h * qd[i]).collect();
            let minus: Vec<f64> = (0..3).map(|i| q[i] - h * qd[i]).collect();
            let numeric = (f.partial(&plus, k) - f.partial(&minus, k)) / (2.0 * h);
            assert!(
                (numeric - f.partial_rate(&q, &qd, k)).abs() < 1e-9,
                "{k}: {numeric} vs {}",
                f.partial_rate(&q, &qd, k)
            );
        }
    }

    #[test]
    fn the_shared_gain_is_seen_by_clones() {
        let gain = CouplingGain::new(0.1);
        let f = IdentifiedSpCoupling::new(0, 1, 2, gain.clone());
        let g = f.clone();
        gain.set(0.4);
        assert_eq!(f.gain().get(), 0.4);
        assert_eq!(g.gain().get(), 0.4);
    }
}
