//! The hybrid engine: integrates flight and stance, localises touchdown and liftoff on the dense
//! output, applies the impact map, kicks and constraint projection.
//!
//! The engine owns only the model, its settings, the scenario and the integrator's step-size
//! hint; the state is passed in and out explicitly (rapier's `step` style), so a run can be saved,
//! restored and replayed bit-exactly.

use std::cell::RefCell;
use std::sync::Arc;

use hoppy_description::{HoppyModel, StepTerms};
use nalgebra::{Vector2, Vector3, Vector4};
use serde::{Deserialize, Serialize};

use crate::integrator::{first_falling_crossing, DenseStep, Dopri5, KinkLog};
use crate::params::{FidelityMode, SimParams};
use crate::plant::{ClampMargins, Command, Evaluation, Plant};
use crate::scenario::Scenario;
use crate::state::{Phase, SimState, StateVector, STATE_LEN};
use crate::SimError;

mod memo;
use memo::{Memo, Reuse};

/// A hybrid event.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum Event {
    /// The toe reached the ground; `dq1_after` is the gantry rate just after the impact map.
    Touchdown {
        /// Time (s).
        t: f64,
        /// Hop number (1-based) this touchdown starts the stance of.
        hop: u32,
        /// Toe position (m).
        pf: [f64; 3],
        /// Gantry rate before the impact (rad/s).
        dq1_before: f64,
        /// Gantry rate after the impact (rad/s).
        dq1_after: f64,
        /// Impulse of the impact in the contact frame, (y, z) (N s).
        impulse: [f64; 2],
        /// Kinetic energy lost (J).
        energy_loss: f64,
    },
    /// The normal force fell below the liftoff threshold.
    Liftoff {
        /// Time (s).
        t: f64,
        /// Hop number (1-based) this liftoff completes.
        hop: u32,
        /// Gantry rate (rad/s).
        dq1: f64,
    },
    /// An impulsive kick was applied.
    Kick {
        /// Time (s).
        t: f64,
        /// Impulse (N s).
        impulse: [f64; 3],
    },
}

impl Event {
    /// When it happened (s).
    pub fn time(&self) -> f64 {
        match self {
            Event::Touchdown { t, .. } | Event::Liftoff { t, .. } | Event::Kick { t, .. } => *t,
        }
    }
}

/// How far the toe must be below the ground for a touchdown (m). A stance keeps the toe at its
/// foothold, which the touchdown search found to within rounding (~1e-15 m below the ground);
/// at a liftoff with a vanishing normal force the toe barely moves, and without this margin
/// that rounding read as an immediate new touchdown, then another liftoff, and so on
/// (chattering, seen in realtime runs). A real touchdown at ~1 m/s is delayed by ~1e-10 s.
pub const TOUCHDOWN_DEPTH: f64 = 1e-10;

/// What an observer sees of each accepted piece of trajectory.
pub struct StepView<'s> {
    /// The accepted step and its dense output, possibly cut at an event: only `[t0, t_stop]` is
    /// part of the trajectory.
    pub step: &'s DenseStep<STATE_LEN>,
    /// End of the valid part of the step.
    pub t_stop: f64,
    /// Phase during the step.
    pub phase: Phase,
    /// Evaluates the dynamics (command, actuators, contact force) at a time inside the step.
    pub eval: &'s mut dyn FnMut(f64) -> (StateVector, Evaluation),
    /// In stance, when the whole step is valid (no event inside it): the largest normal force
    /// over the accepted step's stage evaluations (four interior points and its end), which
    /// the integrator computed anyway. `None` otherwise.
    pub stage_peak_grf_z: Option<f64>,
}

/// Receives the trajectory as it is integrated.
pub trait Observer {
    /// Called for each accepted piece of trajectory, in time order.
    fn on_step(&mut self, view: &mut StepView<'_>);
    /// Called after each hybrid event is applied, with the new state.
    fn on_event(&mut self, event: &Event, state: &SimState);
}

/// An observer that ignores everything.
impl Observer for () {
    fn on_step(&mut self, _: &mut StepView<'_>) {}
    fn on_event(&mut self, _: &Event, _: &SimState) {}
}

/// Two observers in sequence.
impl<A: Observer + ?Sized, B: Observer + ?Sized> Observer for (&mut A, &mut B) {
    fn on_step(&mut self, view: &mut StepView<'_>) {
        self.0.on_step(view);
        self.1.on_step(view);
    }
    fn on_event(&mut self, event: &Event, state: &SimState) {
        self.0.on_event(event, state);
        self.1.on_event(event, state);
    }
}

/// Why [`Engine::advance`] returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// Reached the requested time.
    Time,
    /// Completed the requested number of hops.
    Hops,
}

/// The simulator.
#[derive(Debug, Clone)]
pub struct Engine {
    model: Arc<HoppyModel>,
    params: SimParams,
    scenario: Scenario,
    integrator: Dopri5,
    breakpoints: Vec<f64>,
    memo: Option<Memo>,
}

impl Engine {
    /// A new engine; validates the settings and the scenario.
    pub fn new(
        model: Arc<HoppyModel>,
        params: SimParams,
        scenario: Scenario,
    ) -> Result<Self, SimError> {
        params.validate()?;
        scenario.validate()?;
        let integrator = Dopri5::new(params.tolerances, params.max_step);
        let breakpoints = scenario.breakpoints();
        Ok(Self {
            model,
            params,
            scenario,
            integrator,
            breakpoints,
            memo: None,
        })
    }

    /// The dynamics at `y` in `phase` under `cmd` with the external hip force `ext`, as
    /// [`Plant::evaluate`] (same bits), reusing the engine's last evaluation at the end of a
    /// step when the inputs are the same (all of them, or the state and phase only: then just
    /// the command-dependent part is recomputed).
    pub fn evaluate(
        &self,
        y: &StateVector,
        phase: &Phase,
        cmd: &Command,
        ext: &Vector3<f64>,
    ) -> Evaluation {
        let plant = self.plant();
        match self.memo.as_ref().map(|m| m.lookup(y, phase, cmd, ext)) {
            Some(Reuse::Evaluation(ev)) => ev,
            Some(Reuse::Terms(terms)) => plant.evaluate_with(&terms, y, phase, cmd, ext),
            Some(Reuse::Nothing) | None => plant.evaluate(y, phase, cmd, ext),
        }
    }

    /// The model.
    pub fn model(&self) -> &HoppyModel {
        &self.model
    }

    /// The model, shared.
    pub fn model_arc(&self) -> Arc<HoppyModel> {
        self.model.clone()
    }

    /// The settings.
    pub fn params(&self) -> &SimParams {
        &self.params
    }

    /// The scenario.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// Adds a kick while running (e.g. a user's push from a live view), validated like the
    /// scenario's own kicks. A kick at or before the current time of an impulse is ignored by
    /// the integrator, so callers schedule it at the start of the next step.
    pub fn add_kick(&mut self, kick: crate::scenario::Kick) -> Result<(), SimError> {
        let mut scenario = self.scenario.clone();
        scenario.kicks.push(kick);
        scenario.validate()?;
        self.breakpoints = scenario.breakpoints();
        self.scenario = scenario;
        Ok(())
    }

    /// Drops the kicks added by [`Self::add_kick`] that end before `t` (keeps the breakpoint
    /// list short in long interactive runs). The scenario's own kicks are kept.
    pub fn forget_kicks_before(&mut self, t: f64, keep_first: usize) {
        let n = self.scenario.kicks.len();
        let mut i = keep_first.min(n);
        while i < self.scenario.kicks.len() {
            let k = self.scenario.kicks[i];
            if k.t + k.duration < t {
                self.scenario.kicks.remove(i);
            } else {
                i += 1;
            }
        }
        if self.scenario.kicks.len() != n {
            self.breakpoints = self.scenario.breakpoints();
        }
    }

    /// Integrator work so far.
    pub fn stats(&self) -> crate::integrator::Stats {
        self.integrator.stats
    }

    /// The dynamics of this engine.
    pub fn plant(&self) -> Plant<'_> {
        Plant::new(&self.model, &self.params)
    }

    /// The start state of the scenario.
    pub fn initial_state(&self) -> SimState {
        SimState::new(self.scenario.q0, self.scenario.dq0)
    }

    /// Mechanical energy (kinetic with rotors, plus gravity potential) of a state (J).
    pub fn mechanical_energy(&self, state: &SimState) -> f64 {
        self.plant().mechanical_energy(&state.q(), &state.dq())
    }

    /// Height of the toe above the terrain (m).
    pub fn toe_clearance(&self, q: &Vector4<f64>) -> f64 {
        let p = self.model.toe_position(q);
        p.z - self.model.params().contact.ground_height - self.scenario.terrain.height_at(p.x, p.y)
    }

    /// Constraint error of a stance state: the toe's offset from its foothold along the two
    /// constrained directions (m). Zero in flight.
    pub fn constraint_error(&self, state: &SimState) -> Vector2<f64> {
        match state.phase.foothold() {
            Some(pf) => constraint_residual(&self.model, &state.q(), &pf),
            None => Vector2::zeros(),
        }
    }

    /// Integrates from `state` to time `t_end` (or until the stop condition of the scenario
    /// when `stop_at_hops` is true), evaluating `law` for the command at every evaluation of the
    /// dynamics. The law also gets the rigid-body terms of the state (the reference controller
    /// reads the foot in the hip frame from them); a held command is `|_, _, _, _| cmd`.
    pub fn advance<L, O>(
        &mut self,
        state: &mut SimState,
        t_end: f64,
        stop_at_hops: bool,
        law: &mut L,
        observer: &mut O,
    ) -> Result<StopReason, SimError>
    where
        L: FnMut(f64, &StateVector, &Phase, &StepTerms) -> Command,
        O: Observer + ?Sized,
    {
        self.advance_inner(state, t_end, stop_at_hops, false, law, observer)
    }

    /// [`Self::advance`]; `held`: the law is a held command, so the next call (the next
    /// period) starts at this call's last state under a new command, and the rigid-body terms
    /// of the last stage are kept for it (copying them at every stage costs more than it saves
    /// for a continuous law).
    fn advance_inner<L, O>(
        &mut self,
        state: &mut SimState,
        t_end: f64,
        stop_at_hops: bool,
        held: bool,
        law: &mut L,
        observer: &mut O,
    ) -> Result<StopReason, SimError>
    where
        L: FnMut(f64, &StateVector, &Phase, &StepTerms) -> Command,
        O: Observer + ?Sized,
    {
        if !t_end.is_finite() {
            return Err(SimError::BadParameter {
                name: "t_end",
                reason: format!("must be finite, got {t_end}"),
            });
        }
        let hops_target = if stop_at_hops {
            self.scenario.stop.hops
        } else {
            None
        };
        let mut events_here = 0usize;
        let mut last_event_t = f64::NEG_INFINITY;
        let mut just_lifted = false;
        // First-same-as-last: the derivative and event value at the current state, valid until
        // the phase, the state or the external force changes.
        // With the actuators' clamp margins there, for the integrator's kink hints.
        let mut fsal: Option<(StateVector, f64, ClampMargins)> = None;
        let threshold = self.model.params().contact.liftoff_force;
        let ground = self.model.params().contact.ground_height;
        // Spans shorter than this are rounding (e.g. a breakpoint a few ulps before a period
        // boundary), not something to integrate.
        const SLIVER: f64 = 1e-12;
        while t_end - state.t > SLIVER {
            if hops_target.is_some_and(|h| state.liftoffs >= h) {
                return Ok(StopReason::Hops);
            }
            if self.apply_impulses(state, observer) {
                fsal = None;
            }
            let t_stop = self.next_breakpoint(state.t).min(t_end);
            let model = &*self.model;
            let plant = Plant::new(model, &self.params);
            let terrain = &self.scenario.terrain;
            let scenario = &self.scenario;
            let phase = state.phase;
            let event_value = |ev: &Evaluation| match phase {
                Phase::Flight => {
                    ev.toe.z - ground - terrain.height_at(ev.toe.x, ev.toe.y) + TOUCHDOWN_DEPTH
                }
                Phase::Stance { armed: true, .. } => {
                    ev.liftoff_force.unwrap_or(f64::NAN) - threshold
                }
                Phase::Stance { armed: false, .. } => ev.grf.map_or(f64::NAN, |f| f[1]),
            };
            let (dy0, mut g0, margins0) = match fsal.take() {
                Some(v) => v,
                None => {
                    let memo = self.memo.as_ref();
                    let terms = memo
                        .and_then(|m| m.terms_for(&state.y, &phase))
                        .unwrap_or_else(|| plant.terms(&state.y, &phase));
                    let cmd = law(state.t, &state.y, &phase, &terms);
                    let ext = Vector3::from(scenario.kick_force(state.t));
                    let ev = match memo.map(|m| m.lookup(&state.y, &phase, &cmd, &ext)) {
                        Some(Reuse::Evaluation(ev)) => ev,
                        _ => plant.evaluate_with(&terms, &state.y, &phase, &cmd, &ext),
                    };
                    (ev.dy, event_value(&ev), ev.actuators.margins())
                }
            };
            // A command that jumps at a period boundary can put the state past its event
            // already: the normal force below the liftoff threshold, or the toe below ground
            // (not right after liftoff, where it starts at zero height).
            let violated = match phase {
                Phase::Stance { .. } => g0 <= 0.0,
                Phase::Flight => !just_lifted && g0 < 0.0,
            };
            if violated {
                tracing::trace!(
                    t = state.t,
                    g0,
                    ?phase,
                    "event condition holds at step start"
                );
                let applied = self.apply_event(
                    state,
                    law,
                    observer,
                    false,
                    &mut events_here,
                    &mut last_event_t,
                )?;
                if applied {
                    just_lifted = state.phase == Phase::Flight;
                    fsal = None;
                    continue;
                }
                // The stance goes on: integrate it.
            }
            // The latest stage evaluation with its inputs (after the step: the one at (t1, y1)).
            let mut last_stage: Option<(Command, Vector3<f64>, Evaluation)> = None;
            let mut last_terms: Option<StepTerms> = None;
            // The normal force of the latest stage evaluations, newest at `stage_next - 1`.
            let mut stage_grf = [f64::NEG_INFINITY; Dopri5::EVALS_PER_ATTEMPT];
            let mut stage_next = 0usize;
            let kinks = RefCell::new(KinkLog::new(state.t, margins0));
            let mut rhs = |t: f64, y: &StateVector| -> StateVector {
                let terms = plant.terms(y, &phase);
                let cmd = law(t, y, &phase, &terms);
                let ext = Vector3::from(scenario.kick_force(t));
                if held {
                    last_terms = Some(terms);
                }
                let ev = plant.evaluate_with(&terms, y, &phase, &cmd, &ext);
                kinks.borrow_mut().record(t, ev.actuators.margins());
                last_stage = Some((cmd, ext, ev));
                stage_grf[stage_next % Dopri5::EVALS_PER_ATTEMPT] =
                    ev.grf.map_or(f64::NEG_INFINITY, |f| f[1]);
                stage_next += 1;
                ev.dy
            };
            self.integrator.h_next = state.h_next;
            let step = self
                .integrator
                .step_with_kinks(
                    &mut rhs,
                    &mut || kinks.borrow().first_kink(),
                    state.t,
                    &state.y,
                    &dy0,
                    t_stop,
                )
                .map_err(|e| SimError::Integration {
                    t: state.t,
                    source: e,
                })?;
            state.h_next = self.integrator.h_next;
            // The last evaluation of an accepted step is its FSAL stage at (t1, y1).
            let last = last_stage;
            let g1 = last.map_or(f64::NAN, |e| event_value(&e.2));
            if just_lifted && phase == Phase::Flight {
                // The toe leaves the ground at height zero: only a further descent is a
                // touchdown (an immediate one if it goes straight back down).
                g0 = g0.max(f64::MIN_POSITIVE);
            }
            let mut g = |t: f64| -> f64 {
                if t == step.t1 {
                    return g1;
                }
                let y = step.eval(t);
                match phase {
                    Phase::Flight => {
                        let q: Vector4<f64> = y.fixed_rows::<4>(0).into_owned();
                        let p = model.toe_position(&q);
                        p.z - ground - terrain.height_at(p.x, p.y) + TOUCHDOWN_DEPTH
                    }
                    Phase::Stance { .. } => {
                        let terms = plant.terms(&y, &phase);
                        let cmd = law(t, &y, &phase, &terms);
                        let ext = Vector3::from(scenario.kick_force(t));
                        event_value(&plant.evaluate_with(&terms, &y, &phase, &cmd, &ext))
                    }
                }
            };
            // Toe height is cheap: sample inside the step so that a graze that starts and ends
            // inside one step is seen. The liftoff force is smooth and monotone near liftoff:
            // its end values suffice.
            let samples = match phase {
                Phase::Flight => self.params.event_samples,
                Phase::Stance { .. } => 1,
            };
            let crossing = first_falling_crossing(
                &mut g,
                step.t0,
                step.t1,
                g0,
                samples,
                self.params.event_time_tol,
            );
            let t_valid = crossing.unwrap_or(step.t1);
            // Without an event the step's last stage is the evaluation at (t1, y1): observers
            // asking for the step's end get it without evaluating the dynamics again.
            let end = if crossing.is_none() {
                last.map(|l| l.2)
            } else {
                None
            };
            {
                let mut eval = |t: f64| {
                    if t == step.t1 {
                        if let Some(ev) = end {
                            return (step.y1, ev);
                        }
                    }
                    let y = step.eval(t);
                    let terms = plant.terms(&y, &phase);
                    let cmd = law(t, &y, &phase, &terms);
                    let ext = Vector3::from(scenario.kick_force(t));
                    (y, plant.evaluate_with(&terms, &y, &phase, &cmd, &ext))
                };
                let stage_peak_grf_z = (phase.in_contact()
                    && crossing.is_none()
                    && stage_next >= Dopri5::EVALS_PER_ATTEMPT)
                    .then(|| stage_grf.iter().copied().fold(f64::NEG_INFINITY, f64::max));
                let mut view = StepView {
                    step: &step,
                    t_stop: t_valid,
                    phase,
                    eval: &mut eval,
                    stage_peak_grf_z,
                };
                observer.on_step(&mut view);
            }
            just_lifted = false;
            match crossing {
                None => {
                    state.t = step.t1;
                    state.y = step.y1;
                    let margins1 = last.map_or([1.0; 8], |l| l.2.actuators.margins());
                    fsal = Some((step.dy1, g1, margins1));
                    if let (Some(terms), Some((cmd, ext, eval))) = (last_terms, last) {
                        self.memo = Some(Memo {
                            y: step.y1,
                            foothold: phase.foothold(),
                            terms,
                            cmd,
                            ext,
                            eval,
                        });
                    }
                    if let Phase::Stance {
                        pf,
                        t_touchdown,
                        armed: false,
                    } = phase
                    {
                        let lift = end.and_then(|e| e.liftoff_force);
                        if lift.is_some_and(|f| f > threshold) {
                            state.phase = Phase::Stance {
                                pf,
                                t_touchdown,
                                armed: true,
                            };
                            fsal = lift.map(|f| (step.dy1, f - threshold, margins1));
                        }
                    }
                    if self.params.project_constraint {
                        if let Some(pf) = phase.foothold() {
                            if project_onto_constraint(&plant, &mut state.y, &pf, end.as_ref()) {
                                fsal = None;
                            }
                        }
                    }
                    if self.next_breakpoint(state.t - f64::EPSILON) <= state.t {
                        // The external force switches here: the derivative is stale.
                        fsal = None;
                    }
                }
                Some(te) => {
                    tracing::trace!(te, t0 = step.t0, t1 = step.t1, g0, g1, ?phase, "event");
                    state.t = te;
                    state.y = step.eval(te);
                    self.apply_event(
                        state,
                        law,
                        observer,
                        true,
                        &mut events_here,
                        &mut last_event_t,
                    )?;
                    just_lifted = phase != state.phase && state.phase == Phase::Flight;
                }
            }
        }
        if hops_target.is_some_and(|h| state.liftoffs >= h) {
            return Ok(StopReason::Hops);
        }
        Ok(StopReason::Time)
    }

    /// Counts events at one instant; too many is chattering.
    fn count_event(
        &self,
        t: f64,
        events_here: &mut usize,
        last_event_t: &mut f64,
    ) -> Result<(), SimError> {
        // Events this close together are one instant for the integrator (the event
        // tolerance is far smaller).
        if (t - *last_event_t).abs() < 1e-9 {
            *events_here += 1;
        } else {
            *events_here = 1;
            *last_event_t = t;
        }
        if *events_here > self.params.max_events_per_instant {
            return Err(SimError::Chattering {
                t,
                events: *events_here,
            });
        }
        Ok(())
    }

    /// Applies the event of the current phase at the current state: touchdown, or liftoff if
    /// the freed toe would accelerate away from the ground (faster than
    /// `separation_acceleration`, so that a toe landing at rest again and again with an ever
    /// smaller upward acceleration ends in a stance, not in chattering). Otherwise the stance
    /// goes on with liftoff disarmed: the two-constraint contact sticks tangentially, so its
    /// normal force can fall below the threshold (even below zero) while a free toe would
    /// still fall; staying in contact is then the consistent choice, and it avoids
    /// touchdown/liftoff chattering.
    ///
    /// Reference mode keeps the original's rule for a liftoff found as a crossing inside a step
    /// (`crossing`): it lifts off whatever the toe would do, as the original does.
    /// Returns true if the phase changed.
    fn apply_event<L, O>(
        &self,
        state: &mut SimState,
        law: &mut L,
        observer: &mut O,
        crossing: bool,
        events_here: &mut usize,
        last_event_t: &mut f64,
    ) -> Result<bool, SimError>
    where
        L: FnMut(f64, &StateVector, &Phase, &StepTerms) -> Command,
        O: Observer + ?Sized,
    {
        match state.phase {
            Phase::Flight => {
                self.count_event(state.t, events_here, last_event_t)?;
                self.touchdown(state, observer);
                Ok(true)
            }
            Phase::Stance {
                pf, t_touchdown, ..
            } => {
                let terms = self.plant().terms(&state.y, &state.phase);
                let cmd = law(state.t, &state.y, &state.phase, &terms);
                let ext = Vector3::from(self.scenario.kick_force(state.t));
                let as_original = crossing && self.params.mode == FidelityMode::Reference;
                let free_toe_rises = || {
                    self.plant().free_toe_acceleration_z(&state.y, &cmd, &ext)
                        > self.params.separation_acceleration
                };
                if as_original || free_toe_rises() {
                    self.count_event(state.t, events_here, last_event_t)?;
                    self.liftoff(state, observer);
                    Ok(true)
                } else {
                    state.phase = Phase::Stance {
                        pf,
                        t_touchdown,
                        armed: false,
                    };
                    Ok(false)
                }
            }
        }
    }

    /// Advances one control period of length `dt` holding `cmd` (zero-order hold), with events
    /// localised inside the period.
    pub fn step_period<O: Observer + ?Sized>(
        &mut self,
        state: &mut SimState,
        cmd: Command,
        dt: f64,
        observer: &mut O,
    ) -> Result<(), SimError> {
        if !cmd.is_finite() {
            return Err(SimError::BadCommand { t: state.t });
        }
        if !(dt.is_finite() && dt > 0.0) {
            return Err(SimError::BadParameter {
                name: "dt",
                reason: format!("control period must be positive, got {dt}"),
            });
        }
        let t_end = state.t + dt;
        self.advance_inner(state, t_end, false, true, &mut |_, _, _, _| cmd, observer)?;
        // Land exactly on the period boundary despite rounding in the sum.
        state.t = t_end;
        Ok(())
    }

    fn next_breakpoint(&self, t: f64) -> f64 {
        self.breakpoints
            .iter()
            .copied()
            .find(|&b| b > t + 1e-12)
            .unwrap_or(f64::INFINITY)
    }

    /// Applies the impulsive kicks due at the current time; true if any was applied.
    fn apply_impulses<O: Observer + ?Sized>(
        &mut self,
        state: &mut SimState,
        observer: &mut O,
    ) -> bool {
        let due: Vec<[f64; 3]> = self
            .scenario
            .kicks
            .iter()
            .filter(|k| k.duration == 0.0 && k.t == state.t)
            .map(|k| k.force)
            .collect();
        let any = !due.is_empty();
        for impulse in due {
            let plant = self.plant();
            let q = state.q();
            let dq = state.dq();
            let e0 = plant.mechanical_energy(&q, &dq);
            let jh = self.model.hip_jacobian(&q);
            let gen = jh.transpose() * Vector3::from(impulse);
            let dv = plant.impulse_response(&q, &gen, &state.phase);
            let dq1 = dq + dv;
            state.y.fixed_rows_mut::<4>(4).copy_from(&dq1);
            state.y[13] += plant.mechanical_energy(&q, &dq1) - e0;
            let ev = Event::Kick {
                t: state.t,
                impulse,
            };
            observer.on_event(&ev, state);
        }
        any
    }

    /// Applies touchdown at the current state: the impact map and the start of the stance.
    fn touchdown<O: Observer + ?Sized>(&self, state: &mut SimState, observer: &mut O) {
        let plant = Plant::new(&self.model, &self.params);
        let q = state.q();
        let dq = state.dq();
        let pf = self.model.toe_position(&q);
        let e0 = plant.mechanical_energy(&q, &dq);
        let (dq_plus, impulse) = plant.impact(&q, &dq, &pf);
        state.y.fixed_rows_mut::<4>(4).copy_from(&dq_plus);
        let loss = e0 - plant.mechanical_energy(&q, &dq_plus);
        state.impact_loss += loss;
        state.touchdowns += 1;
        state.phase = Phase::Stance {
            pf: pf.into(),
            t_touchdown: state.t,
            armed: false,
        };
        let ev = Event::Touchdown {
            t: state.t,
            hop: state.touchdowns,
            pf: pf.into(),
            dq1_before: dq[0],
            dq1_after: dq_plus[0],
            impulse: impulse.into(),
            energy_loss: loss,
        };
        observer.on_event(&ev, state);
    }

    fn liftoff<O: Observer + ?Sized>(&self, state: &mut SimState, observer: &mut O) {
        state.liftoffs += 1;
        state.phase = Phase::Flight;
        let ev = Event::Liftoff {
            t: state.t,
            hop: state.liftoffs,
            dq1: state.y[4],
        };
        observer.on_event(&ev, state);
    }
}

/// The toe's offset from the foothold along the contact frame's y and z (spec section 4).
pub fn constraint_residual(
    model: &HoppyModel,
    q: &Vector4<f64>,
    pf: &Vector3<f64>,
) -> Vector2<f64> {
    residual_of_toe(&model.toe_position(q), pf)
}

/// [`constraint_residual`] for a known toe position.
fn residual_of_toe(toe: &Vector3<f64>, pf: &Vector3<f64>) -> Vector2<f64> {
    let d = toe - pf;
    let (ey, ez) = contact_axes(pf);
    Vector2::new(ey.dot(&d), ez.dot(&d))
}

/// The constrained directions of the contact frame at foothold `pf`: `y = z x x` with `x` radial
/// and `z` vertical.
fn contact_axes(pf: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let ez = Vector3::z();
    let radial = Vector3::new(pf.x, pf.y, 0.0);
    let ex = radial.try_normalize(1e-12).unwrap_or_else(Vector3::x);
    (ez.cross(&ex), ez)
}

/// Drift below this (m, m/s) is left alone: projecting costs a fresh derivative evaluation.
const DRIFT_TOLERANCE: f64 = 1e-11;

/// Projects a stance state onto the position and velocity constraints in the inertia metric
/// (the smallest kinetic-energy change), removing integration drift. Returns true if it changed
/// the state. `at_y`: an evaluation of the dynamics at exactly `y` in this stance, if there is
/// one (its toe position and contact Jacobian are the same bits as computing them afresh).
fn project_onto_constraint(
    plant: &Plant<'_>,
    y: &mut StateVector,
    pf: &Vector3<f64>,
    at_y: Option<&Evaluation>,
) -> bool {
    let mut q: Vector4<f64> = y.fixed_rows::<4>(0).into_owned();
    let dq: Vector4<f64> = y.fixed_rows::<4>(4).into_owned();
    let (phi, jc) = match at_y.and_then(|e| e.contact_jacobian.map(|j| (e.toe, j))) {
        Some((toe, jc)) => (residual_of_toe(&toe, pf), jc),
        None => (
            constraint_residual(plant.model, &q, pf),
            plant.model.contact_jacobian(&q, pf),
        ),
    };
    if phi.amax() < DRIFT_TOLERANCE && (jc * dq).amax() < DRIFT_TOLERANCE {
        return false;
    }
    let mut phi = phi;
    for _ in 0..3 {
        if phi.amax() < 1e-14 {
            break;
        }
        q += plant.constraint_correction(&q, pf, &phi);
        phi = constraint_residual(plant.model, &q, pf);
    }
    let jc = plant.model.contact_jacobian(&q, pf);
    let dq = dq + plant.constraint_correction(&q, pf, &(jc * dq));
    y.fixed_rows_mut::<4>(0).copy_from(&q);
    y.fixed_rows_mut::<4>(4).copy_from(&dq);
    true
}
