//! A whole headless run: the scenario from its start state to its stop condition, with the
//! hop table and the events.

use hoppy_description::StepTerms;
use serde::{Deserialize, Serialize};

use crate::engine::{Engine, Event, Observer, StopReason};
use crate::hop_table::{HopObserver, HopRecord, HopRecorder, HopTracker};
use crate::integrator::Stats;
use crate::plant::Command;
use crate::state::{Phase, SimState, StateVector};
use crate::SimError;

/// Result of a headless run.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RunResult {
    /// The hop table.
    pub hops: Vec<HopRecord>,
    /// Every hybrid event, in order.
    pub events: Vec<Event>,
    /// The final state.
    pub final_state: SimState,
    /// Why the run ended.
    pub stop: StopReason,
    /// Integrator work.
    pub stats: Stats,
    /// The lowest hip axis height of the run (m); see [`HopTracker::lowest_hip_height`].
    pub lowest_hip_height_m: f64,
}

/// Runs the engine's scenario with a control law evaluated at every evaluation of the dynamics
/// (as the original simulator does), until its stop condition; `extra` sees the trajectory too.
pub fn run_scenario<L>(
    engine: &mut Engine,
    law: &mut L,
    extra: &mut dyn Observer,
) -> Result<RunResult, SimError>
where
    L: FnMut(f64, &StateVector, &Phase, &StepTerms) -> Command,
{
    let mut state = engine.initial_state();
    let model = engine.model_arc();
    let mut tracker = HopTracker::new(&model, &state);
    let mut rec = HopRecorder {
        hops: HopObserver {
            model: &model,
            tracker: &mut tracker,
        },
        events: Vec::new(),
        extra,
    };
    let t_end = engine.scenario().stop.end_time();
    let stop = engine.advance(&mut state, t_end, true, law, &mut rec)?;
    let events = rec.events;
    Ok(RunResult {
        hops: tracker.table(),
        lowest_hip_height_m: tracker.lowest_hip_height(),
        events,
        final_state: state,
        stop,
        stats: engine.stats(),
    })
}
