//! The live source: a ROS node that subscribes the HOPPY topics, feeds the hub, and turns page
//! controls into `/cmd_speed`, `/sim/kick`, `/sim/pause`, `/sim/reset` and the controller's
//! `vertical_peak` parameter.
//!
//! Its loop blocks on `/joint_states` (at most [`WAIT`]) and then drains the other readers;
//! every reader is best-effort or keeps a bounded history, so a slow viewer loses samples
//! instead of holding up a publisher.

use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, TryRecvError};
use std::sync::Arc;
use std::time::Duration;

use hoppy_ros::msgs::diagnostic_msgs::DiagnosticArray;
use hoppy_ros::msgs::geometry_msgs::Vector3;
use hoppy_ros::msgs::sensor_msgs::JointState;
use hoppy_ros::msgs::std_msgs::{Bool, Float64, String as RosString};
use hoppy_ros::msgs::tf2_msgs::TFMessage;
use hoppy_ros::msgs::{Contact, HopSummary, MotorVoltage, RosMessage};
use hoppy_ros::tap::TapFrame;
use hoppy_ros::{qos, Node, ParamValue, Publisher, QosProfile, Subscription};

use crate::hub::{Control, Hub};
use crate::model::ViewModel;
use crate::page::{to_cdr, Feeder};
use crate::param_client::ParamClient;
use crate::Result;

/// Longest wait on `/joint_states` before the other readers are drained.
pub const WAIT: Duration = Duration::from_millis(5);

/// The topics the live viewer subscribes and advertises, with their types.
pub const TOPICS: &[(&str, &str)] = &[
    ("/joint_states", JointState::TYPE_NAME),
    ("/contact", Contact::TYPE_NAME),
    ("/tf", TFMessage::TYPE_NAME),
    ("/robot_description", RosString::TYPE_NAME),
    ("/hop_summary", HopSummary::TYPE_NAME),
    ("/cmd_speed", Float64::TYPE_NAME),
    ("/motor_voltage", MotorVoltage::TYPE_NAME),
    ("/diagnostics", DiagnosticArray::TYPE_NAME),
];

/// Settings of the live source.
#[derive(Debug, Clone)]
pub struct LiveOptions {
    /// The controller node whose `vertical_peak` the hop-height control sets. Default
    /// `/hoppy_controller`.
    pub controller: String,
    /// Whether the page may send controls. Default true.
    pub controls: bool,
}

impl Default for LiveOptions {
    fn default() -> Self {
        Self {
            controller: "/hoppy_controller".into(),
            controls: true,
        }
    }
}

/// The channels of [`TOPICS`] with their `ros2msg` definitions.
pub fn live_channels() -> Result<Vec<(String, String, String)>> {
    TOPICS
        .iter()
        .map(|(t, ty)| {
            let schema = hoppy_ros::msgs::type_description::full_definition(ty).map_err(|e| {
                crate::ViewError::Cdr {
                    type_name: ty.to_string(),
                    reason: e.to_string(),
                }
            })?;
            Ok((t.to_string(), ty.to_string(), schema))
        })
        .collect()
}

/// A hub for the live topics, drawing the packaged robot until `/robot_description` arrives.
pub fn live_hub() -> Result<Arc<Hub>> {
    Ok(Hub::new(live_channels()?, ViewModel::packaged()?))
}

trait Tap {
    fn drain(&self, feeder: &mut Feeder) -> Result<usize>;
}

struct TypedTap<T: RosMessage> {
    sub: Subscription<T>,
    topic: &'static str,
    stamp: fn(&T) -> Option<u64>,
}

impl<T: RosMessage> Tap for TypedTap<T> {
    fn drain(&self, feeder: &mut Feeder) -> Result<usize> {
        let mut n = 0;
        while let Some(m) = self.sub.take()? {
            let stamp = (self.stamp)(&m).unwrap_or_else(|| feeder.hub().now_ns());
            match to_cdr(&m) {
                Ok(data) => feeder.feed(self.topic, T::TYPE_NAME, stamp, data.into()),
                Err(e) => tracing::warn!(topic = self.topic, error = %e, "cannot encode"),
            }
            n += 1;
        }
        Ok(n)
    }
}

fn tap<T: RosMessage>(
    node: &mut Node,
    topic: &'static str,
    qos: QosProfile,
    stamp: fn(&T) -> Option<u64>,
) -> Result<Box<dyn Tap>> {
    Ok(Box::new(TypedTap {
        sub: node.subscription::<T>(topic, qos)?,
        topic,
        stamp,
    }))
}

fn ns(t: &hoppy_ros::msgs::builtin_interfaces::Time) -> Option<u64> {
    u64::try_from(t.to_nanos()).ok()
}

struct Outputs {
    speed: Publisher<Float64>,
    kick: Publisher<Vector3>,
    pause: Publisher<Bool>,
    reset: Publisher<Bool>,
    params: SyncSender<(String, f64)>,
}

/// Runs the live source until the node's shutdown is requested.
pub fn run(node: Node, hub: Arc<Hub>, opts: &LiveOptions) -> Result<()> {
    run_with_tap(node, hub, opts, None)
}

/// As [`run`]; with `tapped`, `/joint_states`, `/contact`, `/tf` and `/motor_voltage` come
/// from the simulator's recording tap (`hoppy_ros::tap`: samples as CDR, in order; the sender
/// drops what this viewer cannot keep up with) instead of DDS readers of every 1 kHz sample,
/// which delay the simulator's loop.
pub fn run_with_tap(
    mut node: Node,
    hub: Arc<Hub>,
    opts: &LiveOptions,
    mut tapped: Option<Receiver<TapFrame>>,
) -> Result<()> {
    let over_dds = tapped.is_none();
    let joints = match over_dds {
        true => Some(node.subscription::<JointState>("/joint_states", qos::SENSOR_DATA)?),
        false => None,
    };
    let mut taps: Vec<Box<dyn Tap>> = vec![
        tap::<RosString>(&mut node, "/robot_description", qos::LATCHED, |_| None)?,
        tap::<HopSummary>(&mut node, "/hop_summary", qos::DEFAULT, |m| {
            ns(&m.header.stamp)
        })?,
        tap::<Float64>(&mut node, "/cmd_speed", qos::DEFAULT, |_| None)?,
        tap::<DiagnosticArray>(&mut node, "/diagnostics", qos::DEFAULT, |m| {
            ns(&m.header.stamp)
        })?,
    ];
    if over_dds {
        taps.push(tap::<Contact>(
            &mut node,
            "/contact",
            qos::SENSOR_DATA,
            |m| ns(&m.header.stamp),
        )?);
        taps.push(tap::<TFMessage>(&mut node, "/tf", qos::TF, |m| {
            m.transforms.first().and_then(|t| ns(&t.header.stamp))
        })?);
        taps.push(tap::<MotorVoltage>(
            &mut node,
            "/motor_voltage",
            qos::SENSOR_DATA,
            |m| ns(&m.header.stamp),
        )?);
    }
    let (ctl_tx, ctl_rx) = std::sync::mpsc::sync_channel::<Control>(64);
    let outputs = if opts.controls {
        let (ptx, prx) = std::sync::mpsc::sync_channel::<(String, f64)>(16);
        let target = opts.controller.clone();
        let hub2 = Arc::clone(&hub);
        std::thread::Builder::new()
            .name("view-params".into())
            .spawn(move || param_thread(&target, &prx, &hub2))
            .map_err(crate::error::io_err("starting the parameter thread"))?;
        let o = Outputs {
            speed: node.publisher("/cmd_speed", qos::DEFAULT)?,
            kick: node.publisher("/sim/kick", qos::DEFAULT)?,
            pause: node.publisher("/sim/pause", qos::DEFAULT)?,
            reset: node.publisher("/sim/reset", qos::DEFAULT)?,
            params: ptx,
        };
        hub.set_controls(Some(ctl_tx));
        Some(o)
    } else {
        None
    };
    let mut feeder = Feeder::new(Arc::clone(&hub));
    tracing::info!("viewer node up; waiting for /joint_states");
    while !node.shutdown_requested() {
        if let Some(joints) = &joints {
            if let Some(js) = joints.wait(WAIT)? {
                feed_joint_state(&mut feeder, &js);
                while let Some(js) = joints.take()? {
                    feed_joint_state(&mut feeder, &js);
                }
            }
        } else if let Some(rx) = &tapped {
            if !feed_tapped(&mut feeder, rx) {
                tapped = None;
            }
        } else {
            // The simulator's tap has ended: only the DDS topics are left.
            std::thread::sleep(WAIT);
        }
        for t in &taps {
            t.drain(&mut feeder)?;
        }
        if let Some(o) = &outputs {
            handle_controls(o, &ctl_rx, &hub)?;
        }
    }
    hub.set_controls(None);
    Ok(())
}

/// Feeds what the tap has (waiting up to [`WAIT`] for the first sample); false once the tap
/// has ended.
fn feed_tapped(feeder: &mut Feeder, rx: &Receiver<TapFrame>) -> bool {
    let mut next = rx.recv_timeout(WAIT).map_err(|e| match e {
        RecvTimeoutError::Timeout => TryRecvError::Empty,
        RecvTimeoutError::Disconnected => TryRecvError::Disconnected,
    });
    loop {
        match next {
            Ok(f) => {
                if let Some((topic, type_name)) = TOPICS.iter().find(|(t, _)| *t == f.topic) {
                    // The tap's log time is the sample's own stamp (the simulator's step).
                    feeder.feed(topic, type_name, f.log_ns, f.cdr.into());
                }
            }
            Err(TryRecvError::Empty) => return true,
            Err(TryRecvError::Disconnected) => return false,
        }
        next = rx.try_recv();
    }
}

fn feed_joint_state(feeder: &mut Feeder, js: &JointState) {
    let stamp = ns(&js.header.stamp).unwrap_or(0);
    match to_cdr(js) {
        Ok(data) => feeder.feed("/joint_states", JointState::TYPE_NAME, stamp, data.into()),
        Err(e) => tracing::warn!(error = %e, "cannot encode a joint state"),
    }
}

fn handle_controls(o: &Outputs, rx: &Receiver<Control>, hub: &Hub) -> Result<()> {
    loop {
        let c = match rx.try_recv() {
            Ok(c) => c,
            Err(TryRecvError::Empty | TryRecvError::Disconnected) => return Ok(()),
        };
        tracing::info!(control = ?c, "page control");
        match c {
            Control::Speed(v) => {
                o.speed.publish(Float64 { data: v })?;
                // A reader does not see its own participant's samples: show what was sent.
                hub.set_status("cmd_speed_sent", serde_json::json!(v));
                hub.set_status("cmd_speed", serde_json::json!(v));
            }
            Control::VerticalPeak(v) => {
                if o.params.try_send(("vertical_peak".into(), v)).is_err() {
                    tracing::warn!("parameter requests pile up; dropped one");
                }
            }
            Control::Kick(f) => o.kick.publish(Vector3 {
                x: f[0],
                y: f[1],
                z: f[2],
            })?,
            Control::Pause(p) => {
                o.pause.publish(Bool { data: p })?;
                hub.set_status("paused", serde_json::json!(p));
            }
            Control::Reset => o.reset.publish(Bool { data: true })?,
        }
    }
}

fn param_thread(target: &str, rx: &Receiver<(String, f64)>, hub: &Hub) {
    let client = match ParamClient::new(target) {
        Ok(c) => c,
        Err(e) => {
            tracing::warn!(error = %e, "no parameter client: the hop-height control is off");
            return;
        }
    };
    while let Ok((name, value)) = rx.recv() {
        let result = client.set(&name, ParamValue::Double(value), Duration::from_secs(3));
        let shown = match &result {
            Ok(()) => serde_json::json!({"value": value, "ok": true}),
            Err(e) => serde_json::json!({"value": value, "ok": false, "error": e.to_string()}),
        };
        if let Err(e) = result {
            tracing::warn!(error = %e, "parameter set failed");
        }
        hub.set_status(&format!("param:{name}"), shown);
    }
}
