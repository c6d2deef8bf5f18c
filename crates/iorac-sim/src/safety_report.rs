//! The counters of a run's safety layer as data: the supervisor's interventions per kind and
//! motor, its faults and safe-state periods, and the parameter update's counters (dead zone,
//! anti-windup, projection and natural-law steps), as they go into `summary.json`. The
//! matching time-series columns are described in [`crate::runner`].

use std::collections::BTreeMap;

use iorac_control::supervisor::{Fault, JointIntervention, Supervisor};
use iorac_control::{Adaptation, BlockLaw, ParameterBlock};
use serde::Serialize;

/// The supervisor's counters of one run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SupervisorCounts {
    /// Control periods supervised.
    pub periods: u64,
    /// Periods spent in the safe state.
    pub safe_state_periods: u64,
    /// Entries into the safe state.
    pub safe_state_entries: u64,
    /// Periods each fault was detected, by fault name.
    pub faults: BTreeMap<String, u64>,
    /// Periods each intervention acted, by kind, one count per motor.
    pub interventions: BTreeMap<String, Vec<u64>>,
}

impl SupervisorCounts {
    /// The counters of `supervisor`.
    pub fn of(supervisor: &Supervisor) -> Self {
        let counts = supervisor.counts();
        Self {
            periods: counts.periods,
            safe_state_periods: counts.safe_state_periods,
            safe_state_entries: counts.safe_state_entries,
            faults: Fault::ALL
                .iter()
                .map(|&f| (f.name().to_string(), counts.fault(f)))
                .collect(),
            interventions: JointIntervention::ALL
                .iter()
                .map(|&k| {
                    let per_motor = (0..counts.channels()).map(|c| counts.joint(c, k)).collect();
                    (k.name().to_string(), per_motor)
                })
                .collect(),
        }
    }

    /// Sum of the interventions of `kind` over the motors.
    pub fn total(&self, kind: JointIntervention) -> u64 {
        self.interventions
            .get(kind.name())
            .map_or(0, |v| v.iter().sum())
    }
}

/// The projection counters of one block.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BlockProjectionCounts {
    /// Block name.
    pub block: String,
    /// Steps in which the estimate left the set and was projected back.
    pub moved_steps: u64,
    /// Steps whose projection failed numerically (the previous estimate was kept).
    pub failures: u64,
    /// Largest certified duality gap of an LMI projection (0 for polyhedra).
    pub max_gap: f64,
    /// LMI projections above the gap tolerance (still strictly feasible).
    pub inexact_steps: u64,
}

/// The natural-law counters of one block.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BlockNaturalCounts {
    /// Block name.
    pub block: String,
    /// Steps whose length was halved to keep the pseudo-inertia positive definite.
    pub reduced_steps: u64,
    /// Steps skipped.
    pub skipped_steps: u64,
}

/// The parameter update's counters of one run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AdaptationCounts {
    /// Update calls.
    pub updates: u64,
    /// Updates frozen by the dead zone.
    pub dead_zone_steps: u64,
    /// Updates paused by the anti-windup.
    pub paused_steps: u64,
    /// Updates without the limited joints' components of `xi`.
    pub excluded_steps: u64,
    /// Projected blocks.
    pub projection: Vec<BlockProjectionCounts>,
    /// Natural-law blocks.
    pub natural: Vec<BlockNaturalCounts>,
}

impl AdaptationCounts {
    /// The counters of `adaptation` over `blocks` (the controller's parameter blocks).
    pub fn of(adaptation: &Adaptation, blocks: &[ParameterBlock]) -> Self {
        let s = adaptation.statistics();
        let offsets: Vec<usize> = blocks
            .iter()
            .scan(0, |at, b| {
                let start = *at;
                *at += b.len();
                Some(start)
            })
            .collect();
        let name_at = |offset: usize| {
            offsets.iter().position(|&o| o == offset).map_or_else(
                || format!("offset {offset}"),
                |k| blocks[k].name().to_string(),
            )
        };
        let laws = &adaptation.config().laws;
        let projection = adaptation
            .projection_statistics()
            .iter()
            .zip(blocks)
            .enumerate()
            .filter(|(k, _)| matches!(laws.get(*k), Some(BlockLaw::Projection(_))))
            .map(|(_, (p, b))| BlockProjectionCounts {
                block: b.name().to_string(),
                moved_steps: p.moved_steps,
                failures: p.failures,
                max_gap: p.max_gap,
                inexact_steps: p.inexact_steps,
            })
            .collect();
        Self {
            updates: s.updates,
            dead_zone_steps: s.dead_zone_steps,
            paused_steps: s.paused_steps,
            excluded_steps: s.excluded_steps,
            projection,
            natural: adaptation
                .natural_statistics()
                .map(|(offset, n)| BlockNaturalCounts {
                    block: name_at(offset),
                    reduced_steps: n.reduced_steps,
                    skipped_steps: n.skipped_steps,
                })
                .collect(),
        }
    }
}
