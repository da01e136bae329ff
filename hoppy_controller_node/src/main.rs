//! `hoppy_controller_node`: the hopping controller as a ROS 2 node.
//!
//! Subscribes `/joint_states`, `/contact` and `/cmd_speed`; publishes `/motor_voltage`, stamped
//! with the joint state it answers (the simulator's lockstep key), and `/diagnostics`.

use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use hoppy_controller_node::{ControllerInput, HoppingController, HoppingParams};
use hoppy_description::HoppyModel;
use hoppy_ros::msgs::diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue};
use hoppy_ros::msgs::sensor_msgs::JointState;
use hoppy_ros::msgs::std_msgs::{Float64, Header};
use hoppy_ros::msgs::{Contact, MotorVoltage};
use hoppy_ros::{qos, NodeBuilder, ParamDecl};

const JOINTS: [&str; 4] = [
    "boom_yaw_joint",
    "boom_pitch_joint",
    "hip_joint",
    "knee_joint",
];

fn pick(js: &JointState, values: &[f64], name: &str) -> Option<f64> {
    let i = js.name.iter().position(|n| n == name)?;
    values.get(i).copied().filter(|v| v.is_finite())
}

fn input(js: &JointState, in_contact: bool) -> Option<ControllerInput> {
    let t_ns = u64::try_from(js.header.stamp.to_nanos()).ok()?;
    let q = |n| pick(js, &js.position, n);
    let v = |n| pick(js, &js.velocity, n);
    let q_leg = [q(JOINTS[2])?, q(JOINTS[3])?];
    let q_gantry = match (q(JOINTS[0]), q(JOINTS[1])) {
        (Some(a), Some(b)) => Some([a, b]),
        _ => None,
    };
    let dq_leg = match (v(JOINTS[2]), v(JOINTS[3])) {
        (Some(a), Some(b)) => Some([a, b]),
        _ => None,
    };
    let dq_gantry = match (v(JOINTS[0]), v(JOINTS[1])) {
        (Some(a), Some(b)) if q_gantry.is_some() => Some([a, b]),
        _ => None,
    };
    Some(ControllerInput {
        t_ns,
        q_gantry,
        q_leg,
        dq_gantry,
        dq_leg,
        in_contact,
    })
}

fn main() -> std::process::ExitCode {
    match run() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("hoppy_controller_node: error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn run() -> Result<()> {
    let builder = NodeBuilder::from_args(std::env::args(), "hoppy_controller")?;
    if builder.user_args().len() > 1 {
        bail!(
            "unexpected arguments {:?}: hoppy_controller_node takes only --ros-args",
            &builder.user_args()[1..]
        );
    }
    let mut node = builder.build().context("starting the node")?;
    let defaults = HoppingParams::default();
    let mut speed = node.declare_param(
        ParamDecl::new("speed", defaults.speed_command)
            .range(-3.0, 3.0, 0.0)
            .description("commanded forward speed (m/s); also set by /cmd_speed"),
    )?;
    let model = Arc::new(HoppyModel::packaged().context("the packaged model")?);
    let mut params = defaults;
    params.speed_command = speed.get();
    let mut ctrl = HoppingController::new(model, params).context("controller parameters")?;
    ctrl.start();

    let joints = node.subscription::<JointState>("/joint_states", qos::SENSOR_STREAM)?;
    let contacts = node.subscription::<Contact>("/contact", qos::SENSOR_STREAM)?;
    let cmd_speed = node.subscription::<Float64>("/cmd_speed", qos::DEFAULT)?;
    let volts_pub = node.publisher::<MotorVoltage>("/motor_voltage", qos::SENSOR_STREAM)?;
    let diag_pub = node.publisher::<DiagnosticArray>("/diagnostics", qos::DEFAULT)?;

    // Contact samples by stamp (they arrive on their own topic, in either order).
    let mut contact_by_stamp: std::collections::VecDeque<(i64, bool)> = Default::default();
    let mut latest_contact = false;
    let mut pending: Option<JointState> = None;
    let mut last_t: Option<u64> = None;
    let (mut processed, mut rejected) = (0u64, 0u64);
    let mut last_diag = Instant::now();
    while !node.shutdown_requested() {
        if let Some(v) = speed.changed() {
            if let Err(e) = ctrl.set_speed_command(v) {
                tracing::warn!(%e, "speed rejected");
            }
        }
        while let Some(s) = cmd_speed.take()? {
            if let Err(e) = ctrl.set_speed_command(s.data) {
                tracing::warn!(%e, "/cmd_speed rejected");
            }
        }
        while let Some(c) = contacts.take()? {
            latest_contact = c.in_contact;
            contact_by_stamp.push_back((c.header.stamp.to_nanos(), c.in_contact));
            if contact_by_stamp.len() > 64 {
                contact_by_stamp.pop_front();
            }
        }
        if pending.is_none() {
            pending = joints.wait(Duration::from_millis(20))?;
        }
        let Some(js) = pending.take() else {
            continue;
        };
        let stamp = js.header.stamp.to_nanos();
        let paired = contact_by_stamp
            .iter()
            .find(|(t, _)| *t == stamp)
            .map(|(_, c)| *c);
        let in_contact = match paired {
            Some(c) => c,
            None => {
                // Wait briefly for this stamp's contact; a newer joint state ends the wait.
                let deadline = Instant::now() + Duration::from_millis(50);
                let mut found = None;
                while found.is_none() && Instant::now() < deadline {
                    if let Some(c) = contacts.wait(Duration::from_millis(2))? {
                        latest_contact = c.in_contact;
                        let t = c.header.stamp.to_nanos();
                        contact_by_stamp.push_back((t, c.in_contact));
                        if t == stamp {
                            found = Some(c.in_contact);
                        }
                    }
                    if found.is_none() {
                        if let Some(next) = joints.take()? {
                            pending = Some(next);
                            break;
                        }
                    }
                }
                found.unwrap_or(latest_contact)
            }
        };
        let Some(inp) = input(&js, in_contact) else {
            rejected += 1;
            continue;
        };
        // The simulator may resend a step: answer each stamp once.
        if last_t.is_some_and(|t| inp.t_ns <= t) {
            continue;
        }
        last_t = Some(inp.t_ns);
        let out = match ctrl.process(&inp) {
            Ok(o) => o.volts,
            Err(e) => {
                rejected += 1;
                tracing::warn!(%e, "input rejected: zero volts");
                [0.0; 2]
            }
        };
        processed += 1;
        volts_pub.publish(MotorVoltage {
            header: Header::new(js.header.stamp.clone(), ""),
            name: vec![JOINTS[2].into(), JOINTS[3].into()],
            volts: out.to_vec(),
        })?;
        if last_diag.elapsed() > Duration::from_secs(1) {
            last_diag = Instant::now();
            let kv = |k: &str, v: String| KeyValue {
                key: k.into(),
                value: v,
            };
            diag_pub.publish(DiagnosticArray {
                header: Header::new(js.header.stamp.clone(), ""),
                status: vec![DiagnosticStatus {
                    level: DiagnosticStatus::OK,
                    name: "hoppy_controller".into(),
                    message: format!("{:?}", ctrl.phase()),
                    hardware_id: String::new(),
                    values: vec![
                        kv("processed", processed.to_string()),
                        kv("rejected", rejected.to_string()),
                        kv("speed_command", ctrl.params().speed_command.to_string()),
                    ],
                }],
            })?;
        }
    }
    // Leave the motors at zero volts.
    let _ = ctrl.stop();
    volts_pub.publish(MotorVoltage {
        header: Header::new(node.clock().now(), ""),
        name: vec![JOINTS[2].into(), JOINTS[3].into()],
        volts: vec![0.0, 0.0],
    })?;
    Ok(())
}
