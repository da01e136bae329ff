//! The fixed-rate simulation loop, one control period at a time, shared by the in-process
//! closed loop and the ROS node (so both produce the same trajectory from the same commands).
//!
//! Each period: [`Stepper::measurement`] reads the sensors at the period's start (once: the
//! noise generator advances once per period), the caller obtains a command for that
//! measurement, and [`Stepper::step`] holds the command over the period.

use crate::engine::{Engine, Event, Observer};
use crate::hop_table::{HopObserver, HopRecord, HopRecorder, HopTracker};
use crate::plant::Command;
use crate::sensors::{Measurement, SensorModel};
use crate::state::SimState;
use crate::SimError;

/// What happened during one period.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StepOutcome {
    /// Hybrid events (true touchdowns and liftoffs, kicks), in order.
    pub events: Vec<Event>,
    /// Hops completed (liftoff) in this period.
    pub completed_hops: Vec<HopRecord>,
}

/// Sensed contact transitions, as `/contact` reports them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ContactEvent {
    /// No transition at this sample.
    None,
    /// First sample in contact.
    Touchdown,
    /// First sample out of contact.
    Liftoff,
}

/// The fixed-rate loop.
pub struct Stepper {
    engine: Engine,
    state: SimState,
    sensors: SensorModel,
    period_ns: u64,
    k: u64,
    held: Command,
    tracker: HopTracker,
    measured: Option<Measurement>,
    sensed_contact: bool,
    sensed_hops: u32,
    /// The sensors as built, for [`Self::reset`] (same noise sequence after a reset).
    sensors_at_start: SensorModel,
    /// How many kicks the scenario itself has; later ones were added at run time.
    scenario_kicks: usize,
}

impl Stepper {
    /// A loop over `engine` from its scenario's start state, with control period `period_ns`.
    pub fn new(engine: Engine, sensors: SensorModel, period_ns: u64) -> Result<Self, SimError> {
        if period_ns == 0 {
            return Err(SimError::BadParameter {
                name: "period",
                reason: "the control period must be positive".into(),
            });
        }
        let state = engine.initial_state();
        let tracker = HopTracker::new(engine.model(), &state);
        let scenario_kicks = engine.scenario().kicks.len();
        Ok(Self {
            engine,
            state,
            sensors_at_start: sensors.clone(),
            sensors,
            scenario_kicks,
            period_ns,
            k: 0,
            held: Command::ZERO,
            tracker,
            measured: None,
            sensed_contact: false,
            sensed_hops: 0,
        })
    }

    /// The engine.
    pub fn engine(&self) -> &Engine {
        &self.engine
    }

    /// The state.
    pub fn state(&self) -> &SimState {
        &self.state
    }

    /// Index of the current period.
    pub fn period_index(&self) -> u64 {
        self.k
    }

    /// Time of the current period's start (ns), exactly `k * period`.
    pub fn t_ns(&self) -> u64 {
        self.k * self.period_ns
    }

    /// Control period (ns).
    pub fn period_ns(&self) -> u64 {
        self.period_ns
    }

    /// The command held over the last period.
    pub fn held_command(&self) -> Command {
        self.held
    }

    /// The hop table so far.
    pub fn hop_table(&self) -> Vec<HopRecord> {
        self.tracker.table()
    }

    /// The lowest hip axis height since the start or the last reset (m); see
    /// [`HopTracker::lowest_hip_height`].
    pub fn lowest_hip_height(&self) -> f64 {
        self.tracker.lowest_hip_height()
    }

    /// Hops counted by the sensed contact (touchdowns seen by the sensor).
    pub fn sensed_hops(&self) -> u32 {
        self.sensed_hops
    }

    /// The sensor reading at the start of the current period (computed once per period) and
    /// the sensed contact transition it shows.
    pub fn measurement(&mut self) -> (Measurement, ContactEvent) {
        if let Some(m) = self.measured {
            return (m, ContactEvent::None);
        }
        let m =
            crate::closed_loop::measure(&self.engine, &mut self.sensors, &self.state, &self.held);
        self.measured = Some(m);
        let ev = match (self.sensed_contact, m.in_contact) {
            (false, true) => {
                self.sensed_hops += 1;
                ContactEvent::Touchdown
            }
            (true, false) => ContactEvent::Liftoff,
            _ => ContactEvent::None,
        };
        self.sensed_contact = m.in_contact;
        (m, ev)
    }

    /// Pushes the boom at the hip with `force` (N, world x, y, z) for `duration` seconds
    /// starting at the current period (0: an impulse of `force` N s).
    pub fn kick(&mut self, force: [f64; 3], duration: f64) -> Result<(), SimError> {
        // Forget finished run-time kicks so that an interactive session stays cheap.
        self.engine
            .forget_kicks_before(self.state.t, self.scenario_kicks);
        self.engine.add_kick(crate::scenario::Kick {
            t: self.state.t,
            duration,
            force,
        })
    }

    /// Puts the robot back at the scenario's start state, keeping the clock running (time never
    /// goes backwards for ROS consumers). Hop counts, energy accumulators, sensors and the held
    /// command start afresh; run-time kicks are dropped.
    pub fn reset(&mut self) {
        self.engine
            .forget_kicks_before(f64::INFINITY, self.scenario_kicks);
        let mut state = self.engine.initial_state();
        state.t = self.state.t;
        self.tracker = HopTracker::new(self.engine.model(), &state);
        self.state = state;
        self.sensors = self.sensors_at_start.clone();
        self.held = Command::ZERO;
        self.measured = None;
        self.sensed_contact = false;
        self.sensed_hops = 0;
    }

    /// Holds `cmd` over the current period and advances to the next. A non-finite command is
    /// replaced by zero volts.
    pub fn step(&mut self, cmd: Command) -> Result<StepOutcome, SimError> {
        self.step_observed(cmd, &mut ())
    }

    /// [`Self::step`], with `extra` seeing the trajectory.
    pub fn step_observed(
        &mut self,
        cmd: Command,
        extra: &mut dyn Observer,
    ) -> Result<StepOutcome, SimError> {
        if self.measured.is_none() {
            // Keep the sensor and contact bookkeeping in step even if nobody read them.
            let _ = self.measurement();
        }
        let cmd = if cmd.is_finite() { cmd } else { Command::ZERO };
        let t_next = (self.k + 1) * self.period_ns;
        let dt = t_next as f64 * 1e-9 - self.state.t;
        let model = self.engine.model_arc();
        let before = self.tracker.hops.len();
        let mut obs = HopRecorder {
            hops: HopObserver {
                model: &model,
                tracker: &mut self.tracker,
            },
            events: Vec::new(),
            extra,
        };
        self.engine
            .step_period(&mut self.state, cmd, dt, &mut obs)?;
        let events = obs.events;
        self.state.t = t_next as f64 * 1e-9;
        self.held = cmd;
        self.k += 1;
        self.measured = None;
        Ok(StepOutcome {
            completed_hops: self.tracker.hops[before..].to_vec(),
            events,
        })
    }
}
