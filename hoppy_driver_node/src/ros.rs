//! The ROS adapter of `hoppy_driver_node`: parameters -> [`DriverParams`], the I/O loop,
//! `/joint_states`, `/contact`, `/diagnostics` out, `/motor_voltage` and `~/command` in.

use anyhow::{bail, Context, Result};
use hoppy_driver_node::clock::{Clock as _, MonotonicClock};
use hoppy_driver_node::core::{
    CalibrationMode, ContactEvent, ContactSource, Diagnostics, DriverParams, LinkState,
    SensorSample,
};
use hoppy_driver_node::link::DriverLink;
use hoppy_driver_node::transport::SerialConnector;
use hoppy_ros::msgs::builtin_interfaces::Time;
use hoppy_ros::msgs::diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue};
use hoppy_ros::msgs::sensor_msgs::JointState;
use hoppy_ros::msgs::std_msgs::{self, Header};
use hoppy_ros::msgs::{Contact, MotorVoltage};
use hoppy_ros::tap::{publish_tapped, Tap};
use hoppy_ros::{qos, Node, ParamDecl, ParamKind};
use std::time::{Duration, Instant};
use tracing::{info, warn};

/// Joint names on `/joint_states` and `/motor_voltage` (HOPPY_MODEL.md section 1).
const JOINTS: [&str; 2] = ["hip_joint", "knee_joint"];

fn declare<T: ParamKind>(node: &Node, name: &str, default: T, doc: &str) -> Result<T> {
    let p = node
        .declare_param(ParamDecl::new(name, default).read_only().description(doc))
        .with_context(|| format!("parameter {name}"))?;
    Ok(p.get())
}

fn pair(v: &[f64], name: &str) -> Result<[f64; 2]> {
    match v {
        [a, b] => Ok([*a, *b]),
        _ => bail!("parameter {name} needs 2 values [min, max], got {v:?}"),
    }
}

/// Node-level options that are not driver-core parameters.
pub struct NodeOptions {
    /// Enable the motors as soon as the driver is streaming and calibrated (once).
    pub auto_enable: bool,
    /// `/diagnostics` period, s.
    pub diagnostics_period_s: f64,
    /// How long to wait for the controller's answer to the samples just published before
    /// reading the port again, s (0: do not wait).
    pub answer_wait_s: f64,
    /// Unix socket of a recorder to copy `/joint_states`, `/contact` and the received
    /// `/motor_voltage` to (`hoppy_ros::tap`) instead of it reading them over DDS; empty: none.
    pub tap_socket: String,
}

/// Declares every parameter (all read-only: set them with `-p` or `--params-file`) and
/// builds the driver parameters. Defaults come from [`DriverParams::default`].
pub fn declare_params(node: &Node) -> Result<(DriverParams, NodeOptions)> {
    let d = DriverParams::default();
    let mut p = d.clone();
    p.link.port = declare(node, "port", d.link.port, "serial port path")?;
    p.link.baud = u32::try_from(declare(
        node,
        "baud",
        i64::from(d.link.baud),
        "baud rate (921600, PROTOCOL.md)",
    )?)
    .context("baud")?;
    p.link.read_timeout_ms = declare(
        node,
        "read_timeout_ms",
        d.link.read_timeout_ms as i64,
        "port read timeout (ms)",
    )?
    .max(1) as u64;
    p.link.handshake_timeout_ms = declare(
        node,
        "handshake_timeout_ms",
        d.link.handshake_timeout_ms,
        "handshake timeout (ms)",
    )?;
    p.link.handshake_retry_ms = declare(
        node,
        "handshake_retry_ms",
        d.link.handshake_retry_ms,
        "Hello resend period (ms)",
    )?;
    p.link.reconnect_min_ms = declare(
        node,
        "reconnect_min_ms",
        d.link.reconnect_min_ms as i64,
        "first reconnect delay (ms)",
    )?
    .max(1) as u64;
    p.link.reconnect_max_ms = declare(
        node,
        "reconnect_max_ms",
        d.link.reconnect_max_ms as i64,
        "largest reconnect delay (ms)",
    )?
    .max(1) as u64;

    let s = &mut p.safety;
    s.max_volts = declare(node, "max_volts", d.safety.max_volts, "voltage clamp (V)")?;
    s.command_timeout_ms = declare(
        node,
        "command_timeout_ms",
        d.safety.command_timeout_ms,
        "stale /motor_voltage -> 0 V after (ms)",
    )?;
    s.sensor_timeout_ms = declare(
        node,
        "sensor_timeout_ms",
        d.safety.sensor_timeout_ms,
        "no sensor frame -> stalled after (ms)",
    )?;
    s.mcu_watchdog_ms = u16::try_from(declare(
        node,
        "mcu_watchdog_ms",
        i64::from(d.safety.mcu_watchdog_ms),
        "microcontroller command watchdog (ms)",
    )?)
    .context("mcu_watchdog_ms")?;
    s.overcurrent_a = declare(
        node,
        "overcurrent_a",
        d.safety.overcurrent_a,
        "host over-current trip (A, 0 off)",
    )?;
    s.idle_command_period_ms = declare(
        node,
        "idle_command_period_ms",
        d.safety.idle_command_period_ms,
        "zero-command period without sensor frames (ms)",
    )?;

    let c = &mut p.contact;
    c.source = match declare(
        node,
        "contact_source",
        "analog".to_string(),
        "analog | switch",
    )?
    .as_str()
    {
        "analog" => ContactSource::Analog,
        "switch" => ContactSource::Switch,
        other => bail!("contact_source must be analog or switch, not {other}"),
    };
    c.threshold_on = u16::try_from(declare(
        node,
        "contact_threshold_on",
        i64::from(d.contact.threshold_on),
        "ADC counts: contact at or above",
    )?)
    .context("contact_threshold_on")?;
    c.threshold_off = u16::try_from(declare(
        node,
        "contact_threshold_off",
        i64::from(d.contact.threshold_off),
        "ADC counts: no contact at or below",
    )?)
    .context("contact_threshold_off")?;
    c.debounce_ms = declare(
        node,
        "contact_debounce_ms",
        d.contact.debounce_ms,
        "contact debounce (ms)",
    )?;

    let j = &mut p.joints;
    j.calibration = match declare(
        node,
        "calibration",
        "on_request".to_string(),
        "on_request | at_startup | offsets",
    )?
    .as_str()
    {
        "on_request" => CalibrationMode::OnRequest,
        "at_startup" => CalibrationMode::AtStartup,
        "offsets" => CalibrationMode::Offsets,
        other => bail!("calibration must be on_request, at_startup or offsets, not {other}"),
    };
    j.hip_zero_counts = i32::try_from(declare(
        node,
        "hip_zero_counts",
        0_i64,
        "hip counts at the calibration pose (offsets mode)",
    )?)
    .context("hip_zero_counts")?;
    j.knee_zero_counts = i32::try_from(declare(
        node,
        "knee_zero_counts",
        0_i64,
        "knee counts at the calibration pose (offsets mode)",
    )?)
    .context("knee_zero_counts")?;
    j.hip_pose_rad = declare(
        node,
        "hip_pose_rad",
        d.joints.hip_pose_rad,
        "hip angle of the calibration pose (rad)",
    )?;
    j.knee_pose_rad = declare(
        node,
        "knee_pose_rad",
        d.joints.knee_pose_rad,
        "knee angle of the calibration pose (rad)",
    )?;
    j.hip_limits_rad = pair(
        &declare(
            node,
            "hip_limits_rad",
            d.joints.hip_limits_rad.to_vec(),
            "hip soft limits [min, max] (rad)",
        )?,
        "hip_limits_rad",
    )?;
    j.knee_limits_rad = pair(
        &declare(
            node,
            "knee_limits_rad",
            d.joints.knee_limits_rad.to_vec(),
            "knee soft limits [min, max] (rad)",
        )?,
        "knee_limits_rad",
    )?;
    j.velocity_lambda = declare(
        node,
        "velocity_lambda",
        d.joints.velocity_lambda,
        "filtered derivative cutoff (rad/s)",
    )?;

    let opts = NodeOptions {
        auto_enable: declare(
            node,
            "auto_enable",
            false,
            "enable once streaming and calibrated",
        )?,
        diagnostics_period_s: declare(
            node,
            "diagnostics_period_s",
            1.0,
            "/diagnostics period (s)",
        )?,
        answer_wait_s: declare(
            node,
            "answer_wait_s",
            0.0007,
            "after publishing samples, wait this long for the controller's command and send it \
             at once (s; 0: pick it up at the next serial read, a control period later)",
        )?,
        tap_socket: declare(
            node,
            "tap_socket",
            String::new(),
            "Unix socket of a recorder (hoppy record --tap) to copy /joint_states, /contact and \
             the received /motor_voltage to instead of DDS; empty: none",
        )?,
    };
    if !(opts.answer_wait_s.is_finite() && (0.0..=0.1).contains(&opts.answer_wait_s)) {
        bail!(
            "parameter answer_wait_s must be between 0 and 0.1 s, got {}",
            opts.answer_wait_s
        );
    }
    p.validate()?;
    Ok((p, opts))
}

/// `/motor_voltage` to [hip, knee] volts: by name when names are given, else in order.
/// Missing joints give NaN (rejected by the core -> zero volts).
fn volts_of(msg: &MotorVoltage) -> [f64; 2] {
    if msg.name.is_empty() {
        return [0, 1].map(|i| msg.volts.get(i).copied().unwrap_or(f64::NAN));
    }
    JOINTS.map(|j| {
        msg.name
            .iter()
            .position(|n| n == j)
            .and_then(|i| msg.volts.get(i).copied())
            .unwrap_or(f64::NAN)
    })
}

/// Flattens the diagnostics snapshot into key/value pairs (nested keys joined by `.`).
fn key_values(d: &Diagnostics) -> Vec<KeyValue> {
    fn walk(prefix: &str, v: &serde_json::Value, out: &mut Vec<KeyValue>) {
        match v {
            serde_json::Value::Object(m) => {
                for (k, v) in m {
                    let key = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    walk(&key, v, out);
                }
            }
            serde_json::Value::String(s) => out.push(KeyValue {
                key: prefix.into(),
                value: s.clone(),
            }),
            other => out.push(KeyValue {
                key: prefix.into(),
                value: other.to_string(),
            }),
        }
    }
    let mut out = Vec::new();
    if let Ok(v) = serde_json::to_value(d) {
        walk("", &v, &mut out);
    }
    out
}

fn status_of(d: &Diagnostics) -> (u8, String) {
    let (level, msg) = match d.link {
        LinkState::Streaming if d.mcu_faults != 0 => {
            (DiagnosticStatus::ERROR, "microcontroller fault")
        }
        LinkState::Streaming if !d.calibrated => {
            (DiagnosticStatus::WARN, "streaming, not calibrated")
        }
        LinkState::Streaming if d.estop => (DiagnosticStatus::WARN, "streaming, e-stop latched"),
        LinkState::Streaming if d.enabled => (DiagnosticStatus::OK, "streaming, enabled"),
        LinkState::Streaming => (DiagnosticStatus::OK, "streaming, disabled"),
        LinkState::Handshaking => (DiagnosticStatus::WARN, "handshaking"),
        LinkState::Stalled => (DiagnosticStatus::ERROR, "microcontroller stalled"),
        LinkState::Disconnected => (DiagnosticStatus::ERROR, "port disconnected, reconnecting"),
    };
    (level, msg.to_string())
}

/// The stamp of a sample taken at microcontroller time `mcu_ns`, one of a batch read together
/// at host time `now_ns` whose newest sample was taken at `newest_mcu_ns`: the newest is stamped
/// `now_ns` and the others back-dated by the microcontroller's own time between them, so a
/// burst of frames (a busy host, a USB packet of several frames) keeps its 1 ms spacing instead
/// of sharing one stamp, which consumers would take for repeats of one sample. Stamps strictly
/// increase across batches (`last` is the previous one).
fn sample_stamp(last: &mut i64, now_ns: i64, newest_mcu_ns: u64, mcu_ns: u64) -> i64 {
    let back = i64::try_from(newest_mcu_ns.saturating_sub(mcu_ns)).unwrap_or(i64::MAX);
    let stamp = now_ns.saturating_sub(back).max(last.saturating_add(1));
    *last = stamp;
    stamp
}

/// Runs the node until shutdown.
pub fn run(mut node: Node) -> Result<()> {
    let (params, opts) = declare_params(&node)?;
    info!(port = %params.link.port, baud = params.link.baud, "hoppy_driver_node starting");
    let js_pub = node.publisher::<JointState>("/joint_states", qos::SENSOR_STREAM)?;
    let contact_pub = node.publisher::<Contact>("/contact", qos::SENSOR_STREAM)?;
    let diag_pub = node.publisher::<DiagnosticArray>("/diagnostics", qos::DEFAULT)?;
    let volt_sub = node.subscription::<MotorVoltage>("/motor_voltage", qos::SENSOR_DATA)?;
    let cmd_sub = node.subscription::<std_msgs::String>("~/command", qos::DEFAULT)?;
    let connector = SerialConnector {
        path: params.link.port.clone(),
        baud: params.link.baud,
        read_timeout: Duration::from_millis(params.link.read_timeout_ms),
    };
    let core = hoppy_driver_node::core::DriverCore::new(params)?;
    let mut link = DriverLink::new(connector, core);
    let mono = MonotonicClock::new();
    let ros_clock = node.clock();
    let diag_period = Duration::from_secs_f64(opts.diagnostics_period_s.max(0.01));
    let mut next_diag = Instant::now();
    let mut auto_enable = opts.auto_enable;
    let mut last_stamp_ns = i64::MIN;
    let answer_wait = Duration::from_secs_f64(opts.answer_wait_s);
    // A launch starts the recorder and us in any order: connect when it listens.
    let tap = if opts.tap_socket.is_empty() {
        None
    } else {
        info!(socket = %opts.tap_socket, "samples copied to the recorder's tap");
        Some(Tap::connect_when_ready(std::path::Path::new(
            &opts.tap_socket,
        ))?)
    };
    let tap_command = |msg: &MotorVoltage| {
        if let Some(t) = &tap {
            let now = ros_clock.now_nanos().max(0) as u64;
            t.record_now(volt_sub.topic(), now, msg);
        }
    };

    while !node.shutdown_requested() {
        let samples = link.step(&mono);
        let now_ns = ros_clock.now_nanos();
        let newest_mcu_ns = samples.iter().map(|s| s.mcu_time_ns).max().unwrap_or(0);
        let mut last_published = None;
        for s in &samples {
            let stamp = sample_stamp(&mut last_stamp_ns, now_ns, newest_mcu_ns, s.mcu_time_ns);
            publish_sample(&js_pub, &contact_pub, tap.as_ref(), s, stamp);
            last_published = Some(stamp);
        }
        // Only an enabled robot gets answers worth waiting for.
        let awaited =
            last_published.filter(|_| answer_wait > Duration::ZERO && link.core().enabled());
        while let Some(msg) = volt_sub.take()? {
            tap_command(&msg);
            let now = mono.now_ns();
            link.core_mut().set_command(now, volts_of(&msg));
        }
        // Wait for the controller's answer to these samples and send it now: the next serial
        // read blocks until the next frame, and a command picked up then reaches the motors a
        // whole control period later (2 ms instead of 1 from sample to PWM), which the hopping
        // controller without gantry encoders does not survive.
        if let Some(newest) = awaited {
            let deadline = Instant::now() + answer_wait;
            loop {
                let left = deadline.saturating_duration_since(Instant::now());
                if left.is_zero() {
                    break;
                }
                let Some(msg) = volt_sub.wait(left)? else {
                    break;
                };
                tap_command(&msg);
                link.core_mut().set_command(mono.now_ns(), volts_of(&msg));
                if msg.header.stamp.to_nanos() >= newest {
                    break;
                }
            }
        }
        while let Some(cmd) = cmd_sub.take()? {
            handle_command(&mut link, mono.now_ns(), cmd.data.trim());
        }
        if auto_enable
            && link.core().link() == LinkState::Streaming
            && link.core().calibration().is_some()
        {
            auto_enable = false;
            match link.core_mut().set_enable(mono.now_ns(), true) {
                Ok(()) => info!("auto_enable: motors enabled"),
                Err(e) => warn!(%e, "auto_enable refused"),
            }
        }
        link.flush(&mono);
        if Instant::now() >= next_diag {
            next_diag += diag_period;
            let d = link.core().diagnostics(mono.now_ns());
            let (level, message) = status_of(&d);
            let _ = diag_pub.publish(DiagnosticArray {
                header: Header::new(Time::from_nanos(now_ns), ""),
                status: vec![DiagnosticStatus {
                    level,
                    name: format!("{}: microcontroller link", node.name()),
                    message,
                    hardware_id: if d.firmware_id.is_empty() {
                        "hoppy".into()
                    } else {
                        d.firmware_id.clone()
                    },
                    values: key_values(&d),
                }],
            });
        }
    }
    // Leave the motors at zero: disable and push one zero command out.
    let now = mono.now_ns();
    let _ = link.core_mut().set_enable(now, false);
    link.core_mut().poll(now + 1_000_000_000);
    link.flush(&mono);
    info!("hoppy_driver_node stopped");
    Ok(())
}

fn handle_command(link: &mut DriverLink<SerialConnector>, now: u64, cmd: &str) {
    let core = link.core_mut();
    let result = match cmd {
        "enable" => core.set_enable(now, true).map(|_| ()),
        "disable" => core.set_enable(now, false),
        "estop" => {
            core.set_estop(now, true);
            Ok(())
        }
        "release" => {
            core.set_estop(now, false);
            Ok(())
        }
        "calibrate" => core.calibrate(now).map(|c| info!(?c, "calibrated")),
        other => {
            warn!(
                command = other,
                "unknown command (enable|disable|estop|release|calibrate)"
            );
            Ok(())
        }
    };
    match result {
        Ok(()) => info!(command = cmd, "done"),
        Err(e) => warn!(command = cmd, %e, "refused"),
    }
}

fn publish_sample(
    js: &hoppy_ros::Publisher<JointState>,
    contact: &hoppy_ros::Publisher<Contact>,
    tap: Option<&Tap>,
    s: &SensorSample,
    stamp_ns: i64,
) {
    let stamp = Time::from_nanos(stamp_ns);
    let joint_state = JointState {
        header: Header::new(stamp.clone(), ""),
        name: JOINTS.iter().map(|n| n.to_string()).collect(),
        position: s.position.to_vec(),
        velocity: s.velocity.to_vec(),
        effort: s.effort.to_vec(),
    };
    // Tapped samples are logged at their stamp. A failed publish is counted by the publisher.
    let log_ns = stamp_ns.max(0) as u64;
    let _ = publish_tapped(js, tap, log_ns, joint_state);
    let c = Contact {
        header: Header::new(stamp, "toe"),
        in_contact: s.in_contact,
        normal_force: f64::NAN,
        event: match s.contact_event {
            ContactEvent::None => Contact::EVENT_NONE,
            ContactEvent::Touchdown => Contact::EVENT_TOUCHDOWN,
            ContactEvent::Liftoff => Contact::EVENT_LIFTOFF,
        },
        hop_index: s.hop_index,
        source: Contact::SOURCE_FOOT_SWITCH,
    };
    let _ = publish_tapped(contact, tap, log_ns, c);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_burst_of_frames_keeps_its_spacing_and_stamps_always_increase() {
        let mut last = i64::MIN;
        let ms = 1_000_000u64;
        // Frames taken at 5, 6, 7 ms of microcontroller time, read together at 100 ms.
        let stamps: Vec<i64> = [5, 6, 7]
            .map(|t| sample_stamp(&mut last, 100_000_000, 7 * ms, t * ms))
            .to_vec();
        assert_eq!(stamps, [98_000_000, 99_000_000, 100_000_000]);
        // A later batch read "earlier" (host clock jitter) still stamps after the last one.
        assert_eq!(
            sample_stamp(&mut last, 99_500_000, 8 * ms, 8 * ms),
            100_000_001
        );
        // The microcontroller restarted its clock: no negative back-dating, still increasing.
        let a = sample_stamp(&mut last, 200_000_000, ms, 0);
        let b = sample_stamp(&mut last, 200_000_000, ms, ms);
        assert_eq!((a, b), (199_000_000, 200_000_000));
    }

    #[test]
    fn motor_voltage_by_name_or_order() {
        let m = |name: &[&str], volts: &[f64]| MotorVoltage {
            header: Header::default(),
            name: name.iter().map(|s| s.to_string()).collect(),
            volts: volts.to_vec(),
        };
        assert_eq!(volts_of(&m(&[], &[1.0, 2.0])), [1.0, 2.0]);
        assert_eq!(
            volts_of(&m(&["knee_joint", "hip_joint"], &[1.0, 2.0])),
            [2.0, 1.0]
        );
        assert!(volts_of(&m(&["hip_joint"], &[1.0]))[1].is_nan());
        assert!(volts_of(&m(&[], &[1.0]))[1].is_nan());
    }
}
