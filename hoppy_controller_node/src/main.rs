//! `hoppy_controller_node`: the hopping controller as a ROS 2 node (node name
//! `hoppy_controller`).
//!
//! Subscribes `/joint_states` (`sensor_msgs/JointState`), `/contact` (`hoppy_msgs/Contact`) and
//! `/cmd_speed` (`std_msgs/Float64`), and `/sim/reset` (`std_msgs/Bool`: `true` restarts the
//! controller from rest, as the simulator restarts the robot); publishes `/motor_voltage` (`hoppy_msgs/MotorVoltage`,
//! stamped with the joint state it answers: the simulator's lockstep key), `/diagnostics` at
//! 1 Hz of the node clock and `/controller/fx_peak` (the regulated horizontal force peak, at
//! every liftoff). Parameters mirror `HoppingParams` and can be set live; on SIGINT/SIGTERM the
//! node publishes zero volts once and exits 0.

mod adapter;

use std::sync::Arc;
use std::time::{Duration, Instant};

use adapter::{ContactPairing, Gate, JointInput, NodeCounters, NodeParams, StampGate};
use anyhow::{bail, Context, Result};
use hoppy_controller_node::hopping::Transition;
use hoppy_controller_node::{ControllerOutput, HoppingController, HoppingParams};
use hoppy_description::HoppyModel;
use hoppy_ros::msgs::diagnostic_msgs::DiagnosticArray;
use hoppy_ros::msgs::sensor_msgs::JointState;
use hoppy_ros::msgs::std_msgs::{Bool, Float64};
use hoppy_ros::msgs::{Contact, MotorVoltage};
use hoppy_ros::{qos, NodeBuilder, ParamDecl, ParamValue};

/// After the last (zero-volt) command, how long the process stays up at most so the reliable
/// writer can deliver it (it exits as soon as every subscriber has acknowledged it).
const SHUTDOWN_LINGER: Duration = Duration::from_millis(200);

fn main() -> std::process::ExitCode {
    match run() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!(
                "hoppy_controller_node: error: {}",
                hoppy_ros::error::chain_message(e.as_ref())
            );
            std::process::ExitCode::FAILURE
        }
    }
}

fn run() -> Result<()> {
    let builder =
        NodeBuilder::from_args(std::env::args(), hoppy_controller_node::hopping::NODE_NAME)?;
    if builder.user_args().len() > 1 {
        bail!(
            "unexpected arguments {:?}: hoppy_controller_node takes only --ros-args",
            &builder.user_args()[1..]
        );
    }
    let mut node = builder.build().context("starting the node")?;
    let mut params = NodeParams::declare(&node, &HoppingParams::default())
        .context("declaring the parameters")?;
    let contact_wait = node.declare_param(
        ParamDecl::new("contact_wait", 0.1)
            .range(0.0, 1.0, 0.0)
            .description(
                "how long a joint state waits for the /contact of its stamp before the latest \
                 contact is used (s, wall clock)",
            ),
    )?;
    let spin_wait = node.declare_param(
        ParamDecl::new("spin_wait", 0.0)
            .range(0.0, 0.1, 0.0)
            .description(
                "busy-poll (yielding) for the next joint state up to this long before blocking: \
                 less latency for up to this much CPU per sample (s, wall clock; 0: block at once)",
            ),
    )?;
    let model = Arc::new(HoppyModel::packaged().context("the packaged model")?);
    let mut ctrl =
        HoppingController::new(model, params.current()).context("controller parameters")?;
    ctrl.start();

    let joints = node.subscription::<JointState>("/joint_states", qos::SENSOR_STREAM)?;
    let contacts = node.subscription::<Contact>("/contact", qos::SENSOR_STREAM)?;
    let cmd_speed = node.subscription::<Float64>("/cmd_speed", qos::DEFAULT)?;
    // The simulator's reset puts the robot back at rest at its start pose; a controller that
    // kept its phase, filters and regulated force peak would push it over.
    let sim_reset = node.subscription::<Bool>("/sim/reset", qos::DEFAULT)?;
    let volts_pub = node.publisher::<MotorVoltage>("/motor_voltage", qos::SENSOR_STREAM)?;
    let diag_pub = node.publisher::<DiagnosticArray>("/diagnostics", qos::DEFAULT)?;
    let peak_pub = node.publisher::<Float64>("/controller/fx_peak", qos::DEFAULT)?;
    let clock = node.clock();
    tracing::info!(
        speed = ctrl.params().speed_command,
        "hoppy_controller running"
    );

    let mut input = JointInput::default();
    let mut pairing = ContactPairing::default();
    let mut gate = StampGate::default();
    let mut counters = NodeCounters::default();
    let mut last_out: Option<ControllerOutput> = None;
    let mut pending: Option<JointState> = None;
    let mut next_diag_ns = clock.now_nanos();
    while !node.shutdown_requested() {
        if params.changed() {
            if let Err(e) = ctrl.set_params(params.current()) {
                tracing::warn!(%e, "parameters not applied");
            }
        }
        while let Some(s) = cmd_speed.take()? {
            // Through the parameter, so `ros2 param get speed` shows the live command and the
            // same limits apply.
            let r = node.set_params(&[("speed".into(), ParamValue::Double(s.data))]);
            if let Some(bad) = r.iter().find(|r| !r.successful) {
                tracing::warn!(speed = s.data, reason = %bad.reason, "/cmd_speed rejected");
            }
        }
        while let Some(r) = sim_reset.take()? {
            if r.data {
                ctrl.start();
                last_out = None;
                counters.resets += 1;
                tracing::info!(
                    resets = counters.resets,
                    "simulator reset: controller restarted"
                );
            }
        }
        while let Some(c) = contacts.take()? {
            pairing.push(c.header.stamp.to_nanos(), c.in_contact);
        }
        let clock_now = clock.now_nanos();
        if clock_now >= next_diag_ns {
            next_diag_ns = clock_now + 1_000_000_000;
            let d = adapter::diagnostics(clock.now(), last_out.as_ref(), ctrl.params(), &counters);
            diag_pub.publish(d)?;
        }
        joints.set_spin(Duration::from_secs_f64(spin_wait.get()));
        let js = match pending.take() {
            Some(js) => js,
            None => match joints.wait(Duration::from_millis(20))? {
                Some(js) => js,
                None => continue,
            },
        };
        let stamp = js.header.stamp.to_nanos();
        match gate.classify(stamp) {
            Gate::Stale => {
                counters.stale += 1;
                continue;
            }
            Gate::Repeat(volts) => {
                counters.repeated += 1;
                volts_pub.publish(adapter::motor_voltage(js.header.stamp, volts))?;
                continue;
            }
            Gate::New => {}
        }
        // The contact of this stamp: already here, or wait for it until the next joint state
        // or the deadline.
        let mut in_contact = pairing.for_stamp(stamp);
        let deadline = Instant::now() + Duration::from_secs_f64(contact_wait.get());
        while in_contact.is_none() && Instant::now() < deadline {
            let left = deadline.saturating_duration_since(Instant::now());
            if let Some(c) = contacts.wait(left.min(Duration::from_millis(1)))? {
                pairing.push(c.header.stamp.to_nanos(), c.in_contact);
                in_contact = pairing.for_stamp(stamp);
            }
            if in_contact.is_none() {
                if let Some(next) = joints.take()? {
                    // The same stamp again is the source resending this step (a lockstep
                    // simulator whose sample or answer was lost): its contact may be on the
                    // way too, so keep waiting.
                    if next.header.stamp.to_nanos() == stamp {
                        continue;
                    }
                    pending = Some(next);
                    break;
                }
            }
        }
        let in_contact = in_contact.unwrap_or_else(|| {
            counters.unpaired += 1;
            pairing.latest()
        });
        pairing.forget_before(stamp);
        let volts = match input.convert(&js, in_contact) {
            Ok(inp) => match ctrl.process(&inp) {
                Ok(out) => {
                    if matches!(out.transition, Some(Transition::Liftoff { .. })) {
                        peak_pub.publish(Float64 {
                            data: out.horizontal_peak,
                        })?;
                    }
                    last_out = Some(out);
                    out.volts
                }
                Err(e) => {
                    counters.rejected += 1;
                    tracing::warn!(%e, "controller refused the sample: zero volts");
                    [0.0; 2]
                }
            },
            // Logged (rate-limited) by the check.
            Err(_) => {
                counters.rejected += 1;
                [0.0; 2]
            }
        };
        counters.answered += 1;
        gate.answered(stamp, volts);
        volts_pub.publish(adapter::motor_voltage(js.header.stamp, volts))?;
    }
    // Leave the motors at zero volts.
    ctrl.stop();
    volts_pub.publish(adapter::motor_voltage(clock.now(), [0.0; 2]))?;
    if !volts_pub.wait_for_all_acked(SHUTDOWN_LINGER) {
        tracing::warn!("the final zero-volt command was not acknowledged by every subscriber");
    }
    tracing::info!(
        answered = counters.answered,
        rejected = counters.rejected,
        "hoppy_controller stopped"
    );
    Ok(())
}
