//! The fixed-rate closed loop in one process: read the sensors, ask the controller, hold its
//! command for one control period. The ROS node runs the same loop with the controller on the
//! other side of DDS.

use crate::engine::{Engine, Observer, StopReason};
use crate::plant::Command;
use crate::sensors::{Measurement, SensorModel};
use crate::state::SimState;
use crate::stepper::Stepper;
use crate::SimError;

/// Reads the sensors for `state` under the command held now.
pub fn measure(
    engine: &Engine,
    sensors: &mut SensorModel,
    state: &SimState,
    cmd: &Command,
) -> Measurement {
    let ext = nalgebra::Vector3::from(engine.scenario().kick_force(state.t));
    // At a period's start this is usually the engine's last evaluation already.
    let ev = engine.evaluate(&state.y, &state.phase, cmd, &ext);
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

/// Runs the loop until `t_end` (s) or the scenario's number of hops: every period the sensors
/// are read and `controller` returns the command held over the next period; `observer` sees
/// the trajectory.
pub fn run<C>(
    stepper: &mut Stepper,
    t_end: f64,
    controller: &mut C,
    observer: &mut dyn Observer,
) -> Result<StopReason, SimError>
where
    C: FnMut(&Measurement) -> Command,
{
    let hops = stepper.engine().scenario().stop.hops;
    loop {
        if hops.is_some_and(|h| stepper.state().liftoffs >= h) {
            return Ok(StopReason::Hops);
        }
        if stepper.state().t >= t_end - 1e-12 {
            return Ok(StopReason::Time);
        }
        let (m, _) = stepper.measurement();
        let cmd = controller(&m);
        stepper.step_observed(cmd, observer)?;
    }
}
