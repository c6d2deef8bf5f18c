//! The parameter update of paper Eq. (14b), `p_hat_dot = -Gamma^-1 J_p xi`, in explicit Euler
//! at the control period, with the options that keep the estimate physical and bounded:
//!
//! * per block, the law: the paper's gradient law (default), the gradient law followed by
//!   the Gamma-metric projection onto the block's physical set ([`crate::projection`]), or,
//!   for rigid bodies, the natural log-det law ([`crate::natural`]);
//! * a robust modification (Ioannou & Sun, "Robust Adaptive Control", 1996, Ch. 8), leakage
//!   towards a prior estimate `p_0`:
//!   - sigma-modification `-sigma (p_hat - p_0)` (sigma in 1/s; the form of Ioannou & Sun with
//!     leakage gain `sigma Gamma`). Bounds the estimate under any bounded disturbance: with
//!     `V_p = ½ p_tilde^T Gamma p_tilde`, `V_p_dot <= -p_tilde^T J_p xi - sigma/2 |p_tilde|^2_Gamma +
//!     sigma/2 |p - p_0|^2_Gamma`. Trade-off: without disturbance the estimate no longer
//!     converges to `p` (a bias towards `p_0` of order `sigma`), and the tracking error
//!     converges to a residual set instead of zero;
//!   - e-modification `-nu |xi| (p_hat - p_0)` (Narendra & Annaswamy, IEEE TAC 1987; nu in
//!     1/rad for xi in rad/s): the leakage fades as the tracking improves, so the bias vanishes
//!     with the error; the price is weaker protection when `xi` is small but persistent;
//! * a dead zone on `xi` (Ioannou & Sun, Ch. 8; continuous form): the update uses
//!   `xi (1 - delta / |xi|)` for `|xi| > delta` and freezes the estimate for `|xi| <= delta`.
//!   Estimates stay bounded when the disturbance keeps `|xi|` below `delta`; the price is a
//!   tracking error that adaptation no longer reduces below about `delta`, and no convergence
//!   of the estimate inside the zone;
//! * anti-windup while the supervisor limits the command ([`crate::supervisor`]): pause the
//!   update, or drop the limited joints from `xi`.
//!
//! The plain configuration reproduces the paper's law operation for operation. The update
//! allocates nothing.

use iorac_dynamics::Model;
use nalgebra::{DMatrix, DVector, Matrix4};

use crate::blocks::ParameterBlock;
use crate::error::{ControlError, Result};
use crate::natural::{bregman_divergence, natural_step, pseudo_inertia_inverse, NaturalStatistics};
use crate::parameter_set::{ParameterSet, PhysicalSet};
use crate::projection::{ParameterProjection, ProjectionStatistics};
use crate::pseudo_inertia::RIGID_BODY_PARAMETERS;

/// The adaptation law of one parameter block.
#[derive(Clone, Debug, PartialEq, Default)]
pub enum BlockLaw {
    /// Paper Eq. (14b) in explicit Euler (no constraint).
    #[default]
    Gradient,
    /// Eq. (14b) followed by the Gamma-metric projection onto the given physical set.
    Projection(PhysicalSet),
    /// The natural log-det law of a rigid body with scalar gain `gain` (> 0); `J` stays
    /// positive definite. Gamma^-1 is not used for the block.
    Natural {
        /// gamma of `d/dt J^-1 = gamma S(J_p xi)`.
        gain: f64,
    },
}

/// Leakage towards a prior estimate (module doc).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum Leakage {
    /// None (the paper).
    #[default]
    None,
    /// sigma-modification `-sigma (p_hat - p_0)`, sigma in 1/s (> 0).
    Sigma {
        /// sigma (1/s).
        sigma: f64,
    },
    /// e-modification `-nu |xi| (p_hat - p_0)`, nu in 1/rad (> 0).
    E {
        /// nu (1/rad).
        nu: f64,
    },
}

/// What the update does while the supervisor limits some joint's command.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum AntiWindup {
    /// Adapt as if nothing were limited (the paper).
    #[default]
    Off,
    /// Freeze the estimate while any joint is limited.
    Pause,
    /// Drop the limited joints' components of `xi` from the update.
    ExcludeLimitedJoints,
}

/// Options of the parameter update (module doc). `Default` is the paper's law.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct AdaptationConfig {
    /// One law per parameter block, in block order; empty: every block uses
    /// [`BlockLaw::Gradient`].
    pub laws: Vec<BlockLaw>,
    /// Robust modification.
    pub leakage: Leakage,
    /// Prior estimate `p_0` of the leakage (all of `p`); `None`: the initial estimate.
    pub prior: Option<Vec<f64>>,
    /// Dead-zone width `delta` on `|xi|` (rad/s, > 0), `None`: no dead zone.
    pub dead_zone: Option<f64>,
    /// Anti-windup.
    pub anti_windup: AntiWindup,
}

impl AdaptationConfig {
    /// Every block projected onto its plain physical set ([`PhysicalSet::physical`]).
    pub fn projected(blocks: &[ParameterBlock]) -> Self {
        Self {
            laws: blocks
                .iter()
                .map(|b| BlockLaw::Projection(PhysicalSet::physical(b)))
                .collect(),
            ..Self::default()
        }
    }

    /// Whether the configuration is the paper's plain law.
    pub fn is_plain(&self) -> bool {
        self.laws.iter().all(|l| *l == BlockLaw::Gradient)
            && self.leakage == Leakage::None
            && self.dead_zone.is_none()
    }
}

/// Counters of the update.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct AdaptationStatistics {
    /// Update calls.
    pub updates: u64,
    /// Updates frozen by the dead zone.
    pub dead_zone_steps: u64,
    /// Updates paused by the anti-windup.
    pub paused_steps: u64,
    /// Updates that dropped limited joints from `xi`.
    pub excluded_steps: u64,
}

#[derive(Clone, Debug)]
struct NaturalBlock {
    offset: usize,
    gain: f64,
    prior_inverse: Option<Matrix4<f64>>,
    statistics: NaturalStatistics,
}

/// The parameter update with its options and workspace (module doc).
#[derive(Clone, Debug)]
pub struct Adaptation {
    config: AdaptationConfig,
    plain: bool,
    gamma_inv: DMatrix<f64>,
    gamma_inv_diagonal: bool,
    adapt: Vec<bool>,
    /// Whether each parameter is adapted by the Euclidean (gradient or projected) law.
    euclidean: Vec<bool>,
    projection: Option<ParameterProjection>,
    natural: Vec<NaturalBlock>,
    prior: DVector<f64>,
    gradient: DVector<f64>,
    xi_used: DVector<f64>,
    previous: DVector<f64>,
    statistics: AdaptationStatistics,
}

fn option_error(option: &'static str, message: String) -> ControlError {
    ControlError::Adaptation { option, message }
}

impl Adaptation {
    /// The paper's law for `Gamma^-1 = gamma_inv` and the adaptation mask `adapt`.
    pub fn plain(gamma_inv: &DMatrix<f64>, adapt: &[bool]) -> Self {
        let np = adapt.len();
        let gamma_inv_diagonal =
            (0..np).all(|i| (0..np).all(|j| i == j || gamma_inv[(i, j)] == 0.0));
        Self {
            config: AdaptationConfig::default(),
            plain: true,
            gamma_inv: gamma_inv.clone(),
            gamma_inv_diagonal,
            adapt: adapt.to_vec(),
            euclidean: adapt.to_vec(),
            projection: None,
            natural: Vec::new(),
            prior: DVector::zeros(np),
            gradient: DVector::zeros(np),
            xi_used: DVector::zeros(0),
            previous: DVector::zeros(np),
            statistics: AdaptationStatistics::default(),
        }
    }

    /// The update for the parameter `blocks` of the controller's `model` with options
    /// `config`; `p_hat` (the initial estimate) is projected onto the sets of projected
    /// blocks (this can only lower the Lyapunov function). `nq` is the number of controlled
    /// coordinates. Errors say which option is invalid and what is allowed.
    pub fn new(
        model: &Model,
        blocks: &[ParameterBlock],
        gamma_inv: &DMatrix<f64>,
        adapt: &[bool],
        p_hat: &mut [f64],
        nq: usize,
        config: AdaptationConfig,
    ) -> Result<Self> {
        let np: usize = blocks.iter().map(|b| b.len()).sum();
        if adapt.len() != np || p_hat.len() != np || gamma_inv.shape() != (np, np) {
            return Err(ControlError::Dimension {
                what: "parameters of the blocks (adaptation mask, estimate, Gamma^-1)",
                expected: np.to_string(),
                got: format!(
                    "{}, {}, {}x{}",
                    adapt.len(),
                    p_hat.len(),
                    gamma_inv.nrows(),
                    gamma_inv.ncols()
                ),
            });
        }
        let mut adaptation = Self::plain(gamma_inv, adapt);
        adaptation.xi_used = DVector::zeros(nq);
        let laws = if config.laws.is_empty() {
            vec![BlockLaw::Gradient; blocks.len()]
        } else {
            config.laws.clone()
        };
        if laws.len() != blocks.len() {
            return Err(option_error(
                "laws",
                format!(
                    "{} laws given for {} parameter blocks; give one per block (or none for the paper's law)",
                    laws.len(),
                    blocks.len()
                ),
            ));
        }
        match config.leakage {
            Leakage::None => {}
            Leakage::Sigma { sigma } => {
                if !(sigma.is_finite() && sigma > 0.0) {
                    return Err(option_error(
                        "sigma",
                        format!("sigma = {sigma}; it must be finite and > 0 (1/s)"),
                    ));
                }
            }
            Leakage::E { nu } => {
                if !(nu.is_finite() && nu > 0.0) {
                    return Err(option_error(
                        "e_modification",
                        format!("nu = {nu}; it must be finite and > 0 (1/rad)"),
                    ));
                }
            }
        }
        if let Some(d) = config.dead_zone {
            if !(d.is_finite() && d > 0.0) {
                return Err(option_error(
                    "dead_zone",
                    format!("dead-zone width {d}; it must be finite and > 0 (rad/s, on |xi|)"),
                ));
            }
        }
        let prior = match &config.prior {
            None => DVector::from_column_slice(p_hat),
            Some(p0) => {
                if p0.len() != np {
                    return Err(option_error(
                        "prior",
                        format!(
                            "{} prior values given; the plant has {np} parameters",
                            p0.len()
                        ),
                    ));
                }
                if let Some(i) = p0.iter().position(|v| !v.is_finite()) {
                    return Err(option_error(
                        "prior",
                        format!("prior[{i}] = {} is not finite", p0[i]),
                    ));
                }
                DVector::from_column_slice(p0)
            }
        };
        let mut offset = 0;
        let mut sets = Vec::with_capacity(blocks.len());
        let mut any_projection = false;
        for (block, law) in blocks.iter().zip(&laws) {
            let n = block.len();
            let range = offset..offset + n;
            match law {
                BlockLaw::Gradient => sets.push(PhysicalSet::Unconstrained),
                BlockLaw::Projection(set) => {
                    any_projection = true;
                    sets.push(set.clone());
                }
                BlockLaw::Natural { gain } => {
                    sets.push(PhysicalSet::Unconstrained);
                    if !matches!(block, ParameterBlock::RigidBody { .. }) {
                        return Err(option_error(
                            "natural",
                            format!(
                                "block '{}' is not a rigid body; the natural law acts on the pseudo-inertia of the ten standard parameters",
                                block.name()
                            ),
                        ));
                    }
                    if !(gain.is_finite() && *gain > 0.0) {
                        return Err(option_error(
                            "natural",
                            format!(
                                "gain of block '{}' is {gain}; it must be finite and > 0",
                                block.name()
                            ),
                        ));
                    }
                    if range.clone().any(|i| !adapt[i]) {
                        return Err(option_error(
                            "natural",
                            format!(
                                "block '{}': the natural law needs all ten parameters adapted",
                                block.name()
                            ),
                        ));
                    }
                    for i in range.clone() {
                        for j in (0..np).filter(|j| !range.contains(j)) {
                            if adapt[j] && (gamma_inv[(i, j)] != 0.0 || gamma_inv[(j, i)] != 0.0) {
                                return Err(option_error(
                                    "natural",
                                    format!("Gamma^-1 couples parameter {j} with the natural block '{}'; it must be zero there", block.name()),
                                ));
                            }
                        }
                    }
                    let mut p = [0.0; RIGID_BODY_PARAMETERS];
                    p.copy_from_slice(&p_hat[range.clone()]);
                    if pseudo_inertia_inverse(&p).is_none() {
                        return Err(option_error(
                            "natural",
                            format!("the initial estimate of block '{}' has a pseudo-inertia that is not positive definite; the natural law needs a strictly physical start (e.g. project it first)", block.name()),
                        ));
                    }
                    let prior_inverse = if config.leakage == Leakage::None {
                        None
                    } else {
                        let mut q = [0.0; RIGID_BODY_PARAMETERS];
                        q.copy_from_slice(&prior.as_slice()[range.clone()]);
                        Some(pseudo_inertia_inverse(&q).ok_or_else(|| {
                            option_error(
                                "prior",
                                format!("the prior of the natural block '{}' has a pseudo-inertia that is not positive definite; leakage in the mirror coordinates needs a strictly physical prior", block.name()),
                            )
                        })?)
                    };
                    for i in range.clone() {
                        adaptation.euclidean[i] = false;
                    }
                    adaptation.natural.push(NaturalBlock {
                        offset,
                        gain: *gain,
                        prior_inverse,
                        statistics: NaturalStatistics::default(),
                    });
                }
            }
            offset += n;
        }
        if any_projection {
            let set = ParameterSet::new(model, blocks, &sets)?;
            let mut projection = ParameterProjection::new(set, gamma_inv, adapt)?;
            projection.project_initial(p_hat)?;
            adaptation.projection = Some(projection);
        }
        adaptation.plain = config.is_plain();
        adaptation.config = config;
        adaptation.prior = prior;
        Ok(adaptation)
    }

    /// The options.
    pub fn config(&self) -> &AdaptationConfig {
        &self.config
    }
    /// The projection (if any block is projected).
    pub fn projection(&self) -> Option<&ParameterProjection> {
        self.projection.as_ref()
    }
    /// Per-block projection counters (empty without projection).
    pub fn projection_statistics(&self) -> &[ProjectionStatistics] {
        self.projection.as_ref().map_or(&[], |p| p.statistics())
    }
    /// Counters of the natural blocks, with each block's parameter offset.
    pub fn natural_statistics(&self) -> impl Iterator<Item = (usize, NaturalStatistics)> + '_ {
        self.natural.iter().map(|b| (b.offset, b.statistics))
    }
    /// Counters of the update.
    pub fn statistics(&self) -> &AdaptationStatistics {
        &self.statistics
    }
    /// The leakage prior `p_0`.
    pub fn prior(&self) -> &DVector<f64> {
        &self.prior
    }

    /// Recomputes geometry-dependent set constraints after the controller's model moved its
    /// tetrahedron frames (identified geometry); no allocation.
    pub fn refresh_geometry(&mut self, model: &Model) -> Result<()> {
        match &mut self.projection {
            Some(p) => p.refresh_geometry(model),
            None => Ok(()),
        }
    }

    /// One update of `p_hat` from this step's `J_p` (n_p x n_q) and `xi`, over `period`;
    /// `limited[i]`: whether the supervisor limited coordinate i's command this step.
    /// Allocation-free.
    pub fn update(
        &mut self,
        p_hat: &mut DVector<f64>,
        jp: &DMatrix<f64>,
        xi: &DVector<f64>,
        period: f64,
        limited: Option<&[bool]>,
    ) {
        self.statistics.updates += 1;
        let any_limited = limited.is_some_and(|l| l.iter().any(|&x| x));
        if any_limited && self.config.anti_windup == AntiWindup::Pause {
            self.statistics.paused_steps += 1;
            return;
        }
        let exclude = any_limited && self.config.anti_windup == AntiWindup::ExcludeLimitedJoints;
        if self.plain && !exclude {
            self.plain_update(p_hat, jp, xi, period);
            return;
        }
        if self.xi_used.len() != xi.len() {
            // a plain-constructed update used with options cannot happen (options need `new`)
            return;
        }
        self.xi_used.copy_from(xi);
        if let (true, Some(l)) = (exclude, limited) {
            for (i, &lim) in l.iter().enumerate().take(self.xi_used.len()) {
                if lim {
                    self.xi_used[i] = 0.0;
                }
            }
            self.statistics.excluded_steps += 1;
        }
        let scale = match self.config.dead_zone {
            None => 1.0,
            Some(delta) => {
                let norm = self.xi_used.norm();
                if norm <= delta {
                    self.statistics.dead_zone_steps += 1;
                    return;
                }
                1.0 - delta / norm
            }
        };
        let leak = match self.config.leakage {
            Leakage::None => 0.0,
            Leakage::Sigma { sigma } => sigma,
            Leakage::E { nu } => nu * xi.norm(),
        };
        self.gradient.gemv(scale, jp, &self.xi_used, 0.0);
        self.previous.copy_from(p_hat);
        let np = p_hat.len();
        for i in 0..np {
            if !self.euclidean[i] {
                continue;
            }
            let step = if self.gamma_inv_diagonal {
                self.gamma_inv[(i, i)] * self.gradient[i]
            } else {
                let mut s = 0.0;
                for j in 0..np {
                    if self.euclidean[j] {
                        s += self.gamma_inv[(i, j)] * self.gradient[j];
                    }
                }
                s
            };
            p_hat[i] -= if leak == 0.0 {
                period * step
            } else {
                period * (step + leak * (self.previous[i] - self.prior[i]))
            };
        }
        for block in &mut self.natural {
            let o = block.offset;
            let mut p = [0.0; RIGID_BODY_PARAMETERS];
            let mut g = [0.0; RIGID_BODY_PARAMETERS];
            p.copy_from_slice(&p_hat.as_slice()[o..o + RIGID_BODY_PARAMETERS]);
            g.copy_from_slice(&self.gradient.as_slice()[o..o + RIGID_BODY_PARAMETERS]);
            match natural_step(
                &mut p,
                &g,
                block.gain,
                period,
                leak,
                block.prior_inverse.as_ref(),
            ) {
                Some(reduced) => {
                    if reduced {
                        block.statistics.reduced_steps += 1;
                    }
                    p_hat.as_mut_slice()[o..o + RIGID_BODY_PARAMETERS].copy_from_slice(&p);
                }
                None => block.statistics.skipped_steps += 1,
            }
        }
        if let Some(projection) = &mut self.projection {
            projection.project(self.previous.as_slice(), p_hat.as_mut_slice());
        }
    }

    /// Paper Eq. (14b), explicit Euler: `p_hat <- p_hat - period Gamma^-1 J_p xi` over the
    /// adapted entries.
    fn plain_update(
        &mut self,
        p_hat: &mut DVector<f64>,
        jp: &DMatrix<f64>,
        xi: &DVector<f64>,
        period: f64,
    ) {
        self.gradient.gemv(1.0, jp, xi, 0.0);
        let np = p_hat.len();
        if self.gamma_inv_diagonal {
            for i in 0..np {
                if self.adapt[i] {
                    p_hat[i] -= period * self.gamma_inv[(i, i)] * self.gradient[i];
                }
            }
        } else {
            for i in 0..np {
                if self.adapt[i] {
                    let mut s = 0.0;
                    for j in 0..np {
                        if self.adapt[j] {
                            s += self.gamma_inv[(i, j)] * self.gradient[j];
                        }
                    }
                    p_hat[i] -= period * s;
                }
            }
        }
    }

    /// The parameter term of the Lyapunov function for this law (paper Eq. 17 with the
    /// natural blocks' Bregman form): `½ p_tilde^T Gamma p_tilde` over the adapted Euclidean
    /// entries plus `D(p | p_hat) / gamma` per natural block. `None` if the Euclidean block of
    /// `Gamma^-1` is singular or a natural block is not strictly physical. Allocates
    /// (a monitor, not for the control loop).
    pub fn parameter_energy(&self, p_hat: &[f64], p: &[f64]) -> Option<f64> {
        let idx: Vec<usize> = (0..p.len()).filter(|&i| self.euclidean[i]).collect();
        let gamma_inv = DMatrix::from_fn(idx.len(), idx.len(), |r, c| {
            self.gamma_inv[(idx[r], idx[c])]
        });
        let tilde = DVector::from_iterator(idx.len(), idx.iter().map(|&i| p_hat[i] - p[i]));
        let mut energy = if idx.is_empty() {
            0.0
        } else {
            let chol = gamma_inv.cholesky()?;
            0.5 * tilde.dot(&chol.solve(&tilde))
        };
        for block in &self.natural {
            let o = block.offset;
            let mut a = [0.0; RIGID_BODY_PARAMETERS];
            let mut b = [0.0; RIGID_BODY_PARAMETERS];
            a.copy_from_slice(&p[o..o + RIGID_BODY_PARAMETERS]);
            b.copy_from_slice(&p_hat[o..o + RIGID_BODY_PARAMETERS]);
            energy += bregman_divergence(&a, &b)? / block.gain;
        }
        Some(energy)
    }
}
