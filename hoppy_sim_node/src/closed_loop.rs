//! The fixed-rate closed loop in one process: read the sensors, ask the controller, hold its
//! command for one control period. The ROS node runs the same loop with the controller on the
//! other side of DDS.

use crate::engine::{Engine, Observer, StopReason};
use crate::plant::Command;
use crate::sensors::{Measurement, SensorModel};
use crate::state::SimState;
use crate::SimError;

/// Reads the sensors for `state` under the command held now.
pub fn measure(
    engine: &Engine,
    sensors: &mut SensorModel,
    state: &SimState,
    cmd: &Command,
) -> Measurement {
    let plant = engine.plant();
    let ext = nalgebra::Vector3::from(engine.scenario().kick_force(state.t));
    let ev = plant.evaluate(&state.y, &state.phase, cmd, &ext);
    let q = state.q();
    let dq = state.dq();
    sensors.measure(
        state.t,
        [q[0], q[1], q[2], q[3]],
        [dq[0], dq[1], dq[2], dq[3]],
        ev.actuators.torque,
        ev.grf.map(|f| f[1]),
    )
}

/// Runs the loop from `state` until `t_end` or the scenario's number of hops: every `period`
/// seconds the sensors are read and `controller` returns the command held over the next period.
/// A non-finite command is replaced by zero volts (as the driver does).
pub fn run<C, O>(
    engine: &mut Engine,
    sensors: &mut SensorModel,
    state: &mut SimState,
    period: f64,
    t_end: f64,
    controller: &mut C,
    observer: &mut O,
) -> Result<StopReason, SimError>
where
    C: FnMut(&Measurement) -> Command,
    O: Observer + ?Sized,
{
    let hops = engine.scenario().stop.hops;
    let mut cmd = Command::ZERO;
    // Count periods instead of summing floats, so the loop's clock does not drift.
    let t0 = state.t;
    let mut k: u64 = 0;
    loop {
        if hops.is_some_and(|h| state.liftoffs >= h) {
            return Ok(StopReason::Hops);
        }
        if state.t >= t_end - 1e-12 {
            return Ok(StopReason::Time);
        }
        let m = measure(engine, sensors, state, &cmd);
        cmd = controller(&m);
        if !cmd.is_finite() {
            cmd = Command::ZERO;
        }
        k += 1;
        let t_next = t0 + k as f64 * period;
        engine.step_period(state, cmd, t_next - state.t, observer)?;
        state.t = t_next;
    }
}
