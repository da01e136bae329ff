//! The ROS adapter of the simulator: parameters, topics and the stepping loop around
//! [`hoppy_sim_node::Stepper`].

use std::collections::VecDeque;
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use hoppy_description::HoppyModel;
use hoppy_ros::latency::LatencyHistogram;
use hoppy_ros::msgs::builtin_interfaces::Time;
use hoppy_ros::msgs::diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue};
use hoppy_ros::msgs::geometry_msgs::{Quaternion, Transform, TransformStamped, Vector3};
use hoppy_ros::msgs::rosgraph_msgs::Clock;
use hoppy_ros::msgs::sensor_msgs::JointState;
use hoppy_ros::msgs::std_msgs::{self, Header};
use hoppy_ros::msgs::tf2_msgs::TFMessage;
use hoppy_ros::msgs::RosMessage;
use hoppy_ros::msgs::{Contact, HopSummary, MotorVoltage};
use hoppy_ros::tap::{publish_tapped, Tap};
use hoppy_ros::validate::MotorVoltageCheck;
use hoppy_ros::{qos, Node, NodeBuilder, ParamDecl, Publisher, Subscription};
use hoppy_sim_node::{
    Command, ContactEvent, Engine, Event, FidelityMode, HopRecord, Measurement, Scenario,
    SensorModel, SensorParams, SimParams, Stepper,
};
use nalgebra::{Rotation3, UnitQuaternion};

use crate::controls::SimControls;
use crate::schedule::{Schedule, MAX_LAG};

/// Lost CPU time below this is not credited to a command deadline: the accounting's own
/// noise (interrupts, the reading itself) stays far below it.
const LOST_CPU_MIN: Duration = Duration::from_micros(50);

const NODE_NAME: &str = "hoppy_sim";
/// Lockstep: how long a sample waits for its command before it is sent again. Before the
/// first command the controller may not have matched the first sends (volatile writers do not
/// replay them); later, a datagram of the exchange may have been lost, and a reliable reader
/// sees the gap only when a later sample or the writer's next periodic HEARTBEAT (up to 100
/// ms away) arrives: in lockstep no later sample comes until this one is answered.
const LOCKSTEP_RESEND: Duration = Duration::from_millis(20);
/// After the last step: how long the reliable writers get at most to have the last hop
/// summary and diagnostics acknowledged before the participant goes away.
const FINAL_LINGER: Duration = Duration::from_millis(300);
/// How long an interrupted simulator waits at most for its last diagnostics and hop
/// summary to be acknowledged (it exits as soon as they are).
const INTERRUPT_LINGER: Duration = Duration::from_millis(100);
const ACTUATED: [&str; 2] = ["hip_joint", "knee_joint"];

/// How the simulation advances.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Stepping {
    /// Each step waits for the command stamped for it: deterministic, as fast as possible.
    Lockstep,
    /// Steps on the wall clock, holding the latest command.
    Realtime,
}

/// Everything the node reads from its parameters at start-up.
struct Config {
    stepping: Stepping,
    period_ns: u64,
    command_timeout_ns: u64,
    lockstep_timeout: Duration,
    hops: Option<u32>,
    duration_ns: Option<u64>,
    tf_every: u64,
    spin_wait: Duration,
    /// Realtime: hold the start state until the first command (lockstep always does).
    wait_for_first_command: bool,
}

struct Io {
    clock: Publisher<Clock>,
    joints: Publisher<JointState>,
    contact: Publisher<Contact>,
    tf: Option<Publisher<TFMessage>>,
    hops: Publisher<HopSummary>,
    diagnostics: Publisher<DiagnosticArray>,
    commands: Subscription<MotorVoltage>,
    /// Copies of the 1 kHz samples for a recorder in another process (`tap_socket`).
    tap: Option<Tap>,
}

impl Io {
    /// Publishes `msg`, and gives the tap a copy first (log time = the step's time).
    fn send<T: RosMessage>(&self, publisher: &Publisher<T>, t_ns: u64, msg: T) -> Result<()> {
        Ok(publish_tapped(publisher, self.tap.as_ref(), t_ns, msg)?)
    }

    /// A command as received, for the tap.
    fn tap_command(&self, t_ns: u64, mv: &MotorVoltage) {
        if let Some(tap) = &self.tap {
            tap.record_now(self.commands.topic(), t_ns, mv);
        }
    }
}

/// Counters reported on `/diagnostics`.
#[derive(Debug, Default)]
struct Counters {
    steps: u64,
    /// Lockstep: steps run with zero volts because no command came within the timeout.
    /// Realtime: steps run without their own command (the previous one held).
    missed: u64,
    /// Commands that arrived after their step had been run.
    late: u64,
    rejected: u64,
    overruns: u64,
    timeouts: u64,
    /// Lockstep: samples sent again because their command had not come within
    /// [`LOCKSTEP_RESEND`] (after the first command: slow replies or lost datagrams).
    resends: u64,
    /// Realtime: steps whose command deadline moved because the simulator could not run
    /// for part of its wait (its CPU taken by the hypervisor, the process stopped): the
    /// controller on that CPU could not either. `schedule::StepTimes`.
    cpu_lost: u64,
}

/// How many published samples are remembered to match their command.
const IN_FLIGHT_DEPTH: usize = 64;

/// What the loop measures: counters, the command latency (wall time from publishing the
/// sample of a step to receiving the command stamped for it) and the loop rate.
struct LoopStats {
    counters: Counters,
    latency: LatencyHistogram,
    /// Wall time and simulated time (ns) when the first command arrived: the rate is
    /// measured from there, without the start-up and discovery.
    first_command: Option<(Instant, u64)>,
    /// Samples published and not answered yet: stamp (ns) and wall time of publishing.
    in_flight: VecDeque<(u64, Instant)>,
    /// When the last step was run (the rate stops there, not after the final linger).
    stopped: Option<Instant>,
    /// Boom radius (m), for the distance travelled.
    boom_radius: f64,
}

impl LoopStats {
    fn new(boom_radius: f64) -> Self {
        Self {
            boom_radius,
            counters: Counters::default(),
            latency: LatencyHistogram::for_control_loop(),
            first_command: None,
            in_flight: VecDeque::with_capacity(IN_FLIGHT_DEPTH),
            stopped: None,
        }
    }

    /// The sample stamped `t_ns` goes out now.
    fn sent(&mut self, t_ns: u64, at: Instant) {
        if self.in_flight.back().is_some_and(|(t, _)| *t == t_ns) {
            return; // a resend: the latency counts from the first send
        }
        if self.in_flight.len() == IN_FLIGHT_DEPTH {
            self.in_flight.pop_front();
        }
        self.in_flight.push_back((t_ns, at));
    }

    /// A valid command stamped `cmd_ns` arrived at `at`.
    fn command(&mut self, cmd_ns: u64, at: Instant) {
        if self.first_command.is_none() {
            // The first answer waited for discovery: not a latency of the loop.
            self.first_command = Some((at, cmd_ns));
            self.in_flight.retain(|(t, _)| *t > cmd_ns);
            return;
        }
        while let Some((t, sent)) = self.in_flight.front().copied() {
            if t > cmd_ns {
                break;
            }
            self.in_flight.pop_front();
            if t == cmd_ns {
                self.latency.record(at.saturating_duration_since(sent));
            }
        }
    }

    /// Simulated seconds per wall second since the first command (`None` before it).
    fn loop_rate(&self, t_ns: u64) -> Option<f64> {
        let (wall0, t0) = self.first_command?;
        let end = self.stopped.unwrap_or_else(Instant::now);
        let wall = end.saturating_duration_since(wall0).as_secs_f64();
        (wall > 0.0).then(|| t_ns.saturating_sub(t0) as f64 * 1e-9 / wall)
    }
}

/// The TF tree of the serial chain: each link relative to the previous one.
struct TfTree {
    names: Vec<String>,
}

pub fn run(args: impl Iterator<Item = String>) -> Result<()> {
    let builder = NodeBuilder::from_args(args, NODE_NAME)?;
    if builder.user_args().len() > 1 {
        bail!(
            "unexpected arguments {:?}: hoppy_sim_node takes only --ros-args (parameters: mode, \
             stepping, rate, command_timeout, lockstep_timeout, seed, position_noise, force_noise, \
             contact_threshold, scenario_file, urdf_path, hops, duration, publish_tf, tf_rate, \
             spin_wait, wait_for_first_command, tap_socket)",
            &builder.user_args()[1..]
        );
    }
    let mut node = builder.build().context("starting the node")?;
    let p = declare_params(&node)?;
    let (model, urdf_text) = load_model(&p.urdf_path)?;
    let scenario = load_scenario(&p.scenario_file, p.hops, p.duration)?;
    let sim_params = SimParams {
        mode: p.mode,
        ..SimParams::default()
    };
    let engine = Engine::new(model.clone(), sim_params, scenario).context("simulator settings")?;
    let period = 1.0 / p.rate;
    let sensors = SensorModel::new(
        &model,
        SensorParams {
            ideal: p.mode == FidelityMode::Reference
                && p.position_noise == 0.0
                && p.force_noise == 0.0,
            position_noise: [p.position_noise; 4],
            force_noise: p.force_noise,
            contact_threshold: p.contact_threshold,
            seed: p.seed,
            ..SensorParams::default()
        },
        period,
    )
    .context("sensor settings")?;
    let cfg = Config {
        stepping: p.stepping,
        period_ns: (period * 1e9).round() as u64,
        command_timeout_ns: (p.command_timeout * 1e9).round() as u64,
        lockstep_timeout: Duration::from_secs_f64(p.lockstep_timeout),
        hops: (p.hops > 0).then_some(p.hops as u32),
        duration_ns: (p.duration > 0.0).then(|| (p.duration * 1e9).round() as u64),
        tf_every: ((p.rate / p.tf_rate).round() as u64).max(1),
        spin_wait: Duration::from_secs_f64(p.spin_wait),
        wait_for_first_command: p.wait_for_first_command,
    };
    let mut stepper = Stepper::new(engine, sensors, cfg.period_ns)?;

    let description = node.publisher::<std_msgs::String>("/robot_description", qos::LATCHED)?;
    description.publish(std_msgs::String { data: urdf_text })?;
    let io = Io {
        clock: node.publisher("/clock", qos::CLOCK)?,
        joints: node.publisher("/joint_states", qos::SENSOR_STREAM)?,
        contact: node.publisher("/contact", qos::SENSOR_STREAM)?,
        tf: if p.publish_tf {
            Some(node.publisher("/tf", qos::TF)?)
        } else {
            None
        },
        hops: node.publisher("/hop_summary", qos::HOP_SUMMARY)?,
        diagnostics: node.publisher("/diagnostics", qos::DEFAULT)?,
        // Reliable reader: in lockstep every command matters.
        commands: node.subscription("/motor_voltage", qos::SENSOR_STREAM)?,
        tap: if p.tap_socket.is_empty() {
            None
        } else {
            // A launch starts the recorder and us in any order: connect when it listens.
            let tap = Tap::connect_when_ready(std::path::Path::new(&p.tap_socket))?;
            tracing::info!(socket = %p.tap_socket, "1 kHz topics copied to the recorder's tap");
            Some(tap)
        },
    };
    let tf_tree = TfTree {
        names: model
            .kinematics(&hoppy_description::Q::zeros())
            .frame_poses()
            .into_iter()
            .map(|(n, _)| n.to_string())
            .collect(),
    };
    tracing::info!(
        mode = ?p.mode,
        stepping = ?cfg.stepping,
        rate = p.rate,
        "simulating HOPPY; waiting for commands on {}",
        io.commands.topic()
    );
    let mut controls = SimControls::new(&mut node)?;
    let mut stats = LoopStats::new(model.boom_radius());
    let mut schedule = Schedule::new(Instant::now(), cfg.period_ns, MAX_LAG);
    let result = step_loop(
        &node,
        &io,
        &cfg,
        &mut stepper,
        &model,
        &tf_tree,
        &mut controls,
        &mut stats,
        &mut schedule,
    );
    let s = stepper.state();
    let c = &stats.counters;
    let us = |d: Option<Duration>| d.map_or(f64::NAN, |d| d.as_secs_f64() * 1e6);
    // One line with everything a benchmark needs (`key=value`, parsed by the loop benches).
    tracing::info!(
        t = s.t,
        hops = s.liftoffs,
        steps = c.steps,
        loop_rate = stats.loop_rate(stepper.t_ns()).unwrap_or(f64::NAN),
        latency_n = stats.latency.count(),
        latency_p50_us = us(stats.latency.percentile(0.5)),
        latency_p99_us = us(stats.latency.percentile(0.99)),
        latency_max_us = us(stats.latency.max()),
        latency_over_1ms = stats.latency.count_above(Duration::from_millis(1)),
        missed = c.missed,
        late = c.late,
        overruns = c.overruns,
        timeouts = c.timeouts,
        resends = c.resends,
        cpu_lost = c.cpu_lost,
        slips = schedule.slips(),
        rejected = c.rejected,
        "simulation stopped ({})",
        match &result {
            Ok(()) => "done".to_string(),
            Err(e) => hoppy_ros::error::chain_message(e.as_ref()),
        }
    );
    result
}

struct NodeParams {
    mode: FidelityMode,
    stepping: Stepping,
    rate: f64,
    command_timeout: f64,
    lockstep_timeout: f64,
    seed: u64,
    position_noise: f64,
    force_noise: f64,
    contact_threshold: f64,
    scenario_file: String,
    urdf_path: String,
    hops: i64,
    duration: f64,
    publish_tf: bool,
    tf_rate: f64,
    spin_wait: f64,
    wait_for_first_command: bool,
    tap_socket: String,
}

fn declare_params(node: &Node) -> Result<NodeParams> {
    let one_of = |allowed: &'static [&'static str]| {
        move |v: &String| {
            if allowed.contains(&v.as_str()) {
                Ok(())
            } else {
                Err(format!("must be one of {allowed:?}"))
            }
        }
    };
    let mode = node
        .declare_param(
            ParamDecl::new("mode", "reference".to_string())
                .read_only()
                .description("fidelity: reference (as the original simulator) or physical")
                .validate(one_of(&["reference", "physical"])),
        )?
        .get();
    let stepping = node
        .declare_param(
            ParamDecl::new("stepping", "lockstep".to_string())
                .read_only()
                .description("lockstep (wait for each step's command) or realtime (wall clock)")
                .validate(one_of(&["lockstep", "realtime"])),
        )?
        .get();
    let f = |name: &str, default: f64, lo: f64, hi: f64, doc: &str| -> Result<f64> {
        Ok(node
            .declare_param(
                ParamDecl::new(name, default)
                    .range(lo, hi, 0.0)
                    .read_only()
                    .description(doc),
            )?
            .get())
    };
    let s = |name: &str, doc: &str| -> Result<String> {
        Ok(node
            .declare_param(
                ParamDecl::new(name, String::new())
                    .read_only()
                    .description(doc),
            )?
            .get())
    };
    Ok(NodeParams {
        mode: mode.parse().map_err(anyhow::Error::from)?,
        stepping: if stepping == "realtime" {
            Stepping::Realtime
        } else {
            Stepping::Lockstep
        },
        rate: f("rate", 1000.0, 10.0, 10000.0, "control/step rate (Hz)")?,
        command_timeout: f(
            "command_timeout",
            0.05,
            0.001,
            10.0,
            "zero volts when the last command is older than this (s, simulated time)",
        )?,
        lockstep_timeout: f(
            "lockstep_timeout",
            0.5,
            0.001,
            60.0,
            "lockstep: wall time to wait for a step's command before zero volts (s)",
        )?,
        seed: node
            .declare_param(
                ParamDecl::new("seed", 1_i64)
                    .range(0, i64::MAX, 1)
                    .read_only()
                    .description("seed of the sensor noise"),
            )?
            .get() as u64,
        position_noise: f("position_noise", 0.0, 0.0, 1.0, "encoder noise std (rad)")?,
        force_noise: f(
            "force_noise",
            0.0,
            0.0,
            100.0,
            "contact force noise std (N)",
        )?,
        contact_threshold: f(
            "contact_threshold",
            5.0,
            0.0,
            100.0,
            "normal force above which the contact sensor closes (N; physical mode)",
        )?,
        scenario_file: s(
            "scenario_file",
            "YAML scenario (q0, dq0, terrain.obstacles, kicks); empty: the default",
        )?,
        urdf_path: s("urdf_path", "URDF to simulate; empty: the packaged one")?,
        tap_socket: s(
            "tap_socket",
            "Unix socket of a recorder (hoppy run --record) to copy /joint_states, /contact, \
             /clock, /tf and the received /motor_voltage to, instead of it reading them over \
             DDS; empty: none",
        )?,
        hops: node
            .declare_param(
                ParamDecl::new("hops", 0_i64)
                    .range(0, 1_000_000, 1)
                    .read_only()
                    .description("stop after this many hops (0: no limit)"),
            )?
            .get(),
        duration: f(
            "duration",
            0.0,
            0.0,
            1e6,
            "stop at this simulated time (s; 0: no limit)",
        )?,
        publish_tf: node
            .declare_param(
                ParamDecl::new("publish_tf", true)
                    .read_only()
                    .description("publish /tf for the robot's links"),
            )?
            .get(),
        tf_rate: f("tf_rate", 100.0, 1.0, 10000.0, "rate of /tf (Hz)")?,
        wait_for_first_command: node
            .declare_param(
                ParamDecl::new("wait_for_first_command", true)
                    .read_only()
                    .description(
                        "realtime: hold the robot at its start pose and the clock at 0 until \
                         the first /motor_voltage command, as lockstep does (false: the world \
                         runs from the start, unpowered until commanded)",
                    ),
            )?
            .get(),
        spin_wait: f(
            "spin_wait",
            0.0,
            0.0,
            0.1,
            "busy-poll (yielding) for a step's command up to this long before blocking, and in \
             realtime for the last this long before each tick: less latency for up to this \
             much CPU per step (s, wall clock; 0: block at once)",
        )?,
    })
}

fn load_model(path: &str) -> Result<(Arc<HoppyModel>, String)> {
    if path.is_empty() {
        let model = HoppyModel::packaged().context("the packaged model")?;
        return Ok((
            Arc::new(model),
            hoppy_description::PACKAGED_URDF.to_string(),
        ));
    }
    let text = std::fs::read_to_string(path).with_context(|| format!("reading URDF {path}"))?;
    let params = hoppy_description::HoppyParams::packaged()?;
    let model = HoppyModel::from_urdf_str(&text, params).with_context(|| format!("URDF {path}"))?;
    Ok((Arc::new(model), text))
}

fn load_scenario(path: &str, hops: i64, duration: f64) -> Result<Scenario> {
    let mut scenario = if path.is_empty() {
        Scenario::default()
    } else {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading scenario {path}"))?;
        serde_yaml::from_str(&text).with_context(|| format!("parsing scenario {path}"))?
    };
    // The node's own hops/duration parameters decide when it stops.
    scenario.stop.hops = (hops > 0).then_some(hops as u32);
    scenario.stop.duration = (duration > 0.0).then_some(duration);
    scenario.validate().context("invalid scenario")?;
    Ok(scenario)
}

fn stamp(ns: u64) -> Time {
    Time::from_nanos(ns as i64)
}

/// One step's sample as it goes on the wire.
struct Sample {
    m: Measurement,
    event: ContactEvent,
    t_ns: u64,
    hop_index: u32,
    with_tf: bool,
}

fn publish_step(io: &Io, model: &HoppyModel, tf: &TfTree, sample: &Sample) -> Result<()> {
    let Sample {
        m,
        event,
        t_ns,
        hop_index,
        with_tf,
    } = sample;
    let (event, t_ns, hop_index, with_tf) = (*event, *t_ns, *hop_index, *with_tf);
    let t = stamp(t_ns);
    io.send(&io.clock, t_ns, Clock { clock: t.clone() })?;
    io.send(
        &io.contact,
        t_ns,
        Contact {
            header: Header::new(t.clone(), "toe_link"),
            in_contact: m.in_contact,
            normal_force: m.normal_force,
            event: match event {
                ContactEvent::None => Contact::EVENT_NONE,
                ContactEvent::Touchdown => Contact::EVENT_TOUCHDOWN,
                ContactEvent::Liftoff => Contact::EVENT_LIFTOFF,
            },
            hop_index,
            source: Contact::SOURCE_SIMULATED,
        },
    )?;
    io.send(
        &io.joints,
        t_ns,
        JointState {
            header: Header::new(t.clone(), ""),
            name: model.joint_names().iter().map(|s| s.to_string()).collect(),
            position: m.q.to_vec(),
            velocity: m.dq.to_vec(),
            effort: m.effort.to_vec(),
        },
    )?;
    if let (true, Some(pub_tf)) = (with_tf, &io.tf) {
        let kin = model.kinematics(&hoppy_description::Q::from(m.q));
        let poses = kin.frame_poses();
        let mut transforms = Vec::with_capacity(poses.len());
        for i in 1..poses.len() {
            let (parent, child) = (&poses[i - 1].1, &poses[i].1);
            let rot = parent.rotation.transpose() * child.rotation;
            let trans = parent.rotation.transpose() * (child.translation - parent.translation);
            let qn = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(rot));
            transforms.push(TransformStamped {
                header: Header::new(t.clone(), tf.names[i - 1].clone()),
                child_frame_id: tf.names[i].clone(),
                transform: Transform {
                    translation: Vector3 {
                        x: trans.x,
                        y: trans.y,
                        z: trans.z,
                    },
                    rotation: Quaternion {
                        x: qn.i,
                        y: qn.j,
                        z: qn.k,
                        w: qn.w,
                    },
                },
            });
        }
        io.send(pub_tf, t_ns, TFMessage { transforms })?;
    }
    Ok(())
}

/// Waits for the command stamped `t_ns`. `None`: none arrived within the timeout.
fn wait_lockstep(
    io: &Io,
    check: &mut MotorVoltageCheck,
    stats: &mut LoopStats,
    t_ns: u64,
    timeout: Duration,
    node: &Node,
) -> Result<Option<[f64; 2]>> {
    let deadline = Instant::now() + timeout;
    loop {
        if node.shutdown_requested() {
            return Ok(None);
        }
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return Ok(None);
        }
        // Wake up now and then to notice a shutdown request.
        let Some(mv) = io.commands.wait(left.min(Duration::from_millis(100)))? else {
            continue;
        };
        io.tap_command(t_ns, &mv);
        let cmd_ns = mv.header.stamp.to_nanos();
        match check.check(&mv, cmd_ns) {
            Ok(v) => {
                if cmd_ns == t_ns as i64 {
                    stats.command(t_ns, Instant::now());
                    return Ok(Some([v[0], v[1]]));
                }
                // A reply to an earlier step (e.g. one we resent): not this step's.
                if cmd_ns < t_ns as i64 {
                    stats.counters.late += 1;
                }
            }
            Err(reason) => {
                stats.counters.rejected += 1;
                tracing::warn!(%reason, "rejected motor voltage command");
            }
        }
    }
}

/// Waits for the command stamped for `sample`'s step, publishing the sample again every
/// [`LOCKSTEP_RESEND`]. `give_up`: after this long in all, `None` (the step runs at zero
/// volts); without it (the first command: the controller may still be starting) only a
/// shutdown request ends the wait, also with `None`.
#[allow(clippy::too_many_arguments)]
fn wait_resending(
    io: &Io,
    model: &HoppyModel,
    tf: &TfTree,
    check: &mut MotorVoltageCheck,
    stats: &mut LoopStats,
    sample: &Sample,
    node: &Node,
    give_up: Option<Duration>,
) -> Result<Option<[f64; 2]>> {
    let start = Instant::now();
    let mut tries = 0u32;
    while !node.shutdown_requested() {
        let slice = match give_up {
            Some(total) => match total.checked_sub(start.elapsed()) {
                Some(left) if !left.is_zero() => left.min(LOCKSTEP_RESEND),
                _ => return Ok(None),
            },
            None => LOCKSTEP_RESEND,
        };
        if let Some(v) = wait_lockstep(io, check, stats, sample.t_ns, slice, node)? {
            return Ok(Some(v));
        }
        if give_up.is_none() {
            if tries % 50 == 0 {
                tracing::info!("waiting for a controller on {}", io.commands.topic());
            }
        } else {
            stats.counters.resends += 1;
        }
        tries += 1;
        publish_step(io, model, tf, sample)?;
    }
    Ok(None)
}

// The loop's whole context, passed explicitly (no hidden state).
#[allow(clippy::too_many_arguments)]
fn step_loop(
    node: &Node,
    io: &Io,
    cfg: &Config,
    stepper: &mut Stepper,
    model: &HoppyModel,
    tf: &TfTree,
    controls: &mut SimControls,
    stats: &mut LoopStats,
    schedule: &mut Schedule,
) -> Result<()> {
    let vmax = model.motor(hoppy_description::Actuator::Hip).max_voltage;
    let mut check = MotorVoltageCheck::new(&ACTUATED, vmax * 1.0001);
    let mut got_first_command = false;
    let tick_wait = hoppy_ros::DeadlineWait::new(cfg.spin_wait);
    // This thread's own accounting: it waits for the commands.
    let lost_cpu = hoppy_ros::LostCpu::open().ok();
    let mut last_cmd: Option<(u64, [f64; 2])> = None;
    let mut last_diag = Instant::now();
    let mut last_liftoff: Option<PreviousLiftoff> = None;
    let mut resets_seen = controls.resets();
    loop {
        if node.shutdown_requested() {
            // Interrupted (Ctrl-C): the run's final state, so that a supervisor such as
            // `hoppy run --view` can still report the distance and simulated time.
            publish_diagnostics(io, stats, stepper, schedule)?;
            acknowledged(io, INTERRUPT_LINGER);
            return Ok(());
        }
        // Kicks, resets and pauses (a pause shifts the wall-clock schedule).
        schedule.shift(controls.before_step(node, stepper)?);
        if controls.resets() != resets_seen {
            // The robot is back at the start: the next hop is a first hop again (its cycle
            // would otherwise span the jump back, with a distance it never travelled).
            resets_seen = controls.resets();
            last_liftoff = None;
        }
        let t_ns = stepper.t_ns();
        if cfg.hops.is_some_and(|h| stepper.state().liftoffs >= h)
            || cfg.duration_ns.is_some_and(|d| t_ns >= d)
        {
            stats.stopped = Some(Instant::now());
            publish_diagnostics(io, stats, stepper, schedule)?;
            // The reliable writers deliver the last hop summary and diagnostics before the
            // participant goes away: asked for at once, a lost one is repaired now, not at
            // the next periodic heartbeat.
            acknowledged(io, FINAL_LINGER);
            return Ok(());
        }
        let (m, event) = stepper.measurement();
        let k = stepper.period_index();
        let mut sample = Sample {
            m,
            event,
            t_ns,
            hop_index: stepper.sensed_hops(),
            with_tf: k % cfg.tf_every == 0,
        };
        stats.sent(t_ns, Instant::now());
        publish_step(io, model, tf, &sample)?;
        // A resend repeats the sample, not its contact event or TF.
        sample.event = ContactEvent::None;
        sample.with_tf = false;

        let volts = match cfg.stepping {
            Stepping::Lockstep => {
                // Until the first command the controller may not be matched yet: wait for
                // it without limit; later, zero volts after `lockstep_timeout`.
                let give_up = got_first_command.then_some(cfg.lockstep_timeout);
                let v = wait_resending(io, model, tf, &mut check, stats, &sample, node, give_up)?;
                match v {
                    Some(v) => {
                        if !got_first_command {
                            got_first_command = true;
                            io.commands.set_spin(cfg.spin_wait);
                        }
                        last_cmd = Some((t_ns, v));
                        v
                    }
                    None => {
                        stats.counters.missed += 1;
                        tracing::warn!(t_ns, "no command for this step: zero volts");
                        [0.0; 2]
                    }
                }
            }
            Stepping::Realtime => {
                let mut answered = false;
                if cfg.wait_for_first_command && !got_first_command {
                    // As the robot is held at its start pose until its motors are first driven
                    // (the fake microcontroller does the same): otherwise the controller's
                    // discovery time decides how far the unpowered robot has fallen.
                    let held = Instant::now();
                    let Some(v) =
                        wait_resending(io, model, tf, &mut check, stats, &sample, node, None)?
                    else {
                        continue; // shutdown requested
                    };
                    got_first_command = true;
                    io.commands.set_spin(cfg.spin_wait);
                    last_cmd = Some((t_ns, v));
                    answered = true;
                    // The wall-clock schedule starts now.
                    let held = held.elapsed();
                    tracing::info!(
                        held_ms = held.as_secs_f64() * 1e3,
                        "first command: the realtime clock starts"
                    );
                    schedule.shift(held);
                }
                let mut end = schedule.end_of_step(k, Instant::now());
                // Polling for the command, the simulator accounts for its whole wait but what
                // its CPU was taken away for (hoppy_ros::lost_cpu): credited to the deadline.
                let wait_start = lost_cpu.as_ref().and_then(|c| c.mark());
                let mut credited = false;
                loop {
                    if answered {
                        // This step's command is here: wait for the tick (later arrivals are
                        // taken at the next step), polling its last `spin_wait`.
                        tick_wait.wait_until(end.tick);
                        break;
                    }
                    let now = Instant::now();
                    let left = end.command_deadline.saturating_duration_since(now);
                    if left.is_zero() {
                        if end.extend_after_stall(now) {
                            credited = true;
                            tracing::debug!(
                                t_ns,
                                "the simulator was stopped past its command deadline"
                            );
                            continue;
                        }
                        let lost = lost_cpu
                            .as_ref()
                            .zip(wait_start.as_ref())
                            .and_then(|(c, m)| c.lost_since(m));
                        if let Some(lost) = lost.filter(|l| *l >= LOST_CPU_MIN) {
                            if end.extend_for_lost_cpu(lost, now) {
                                credited = true;
                                continue;
                            }
                        }
                        break;
                    }
                    let Some(mv) = io.commands.wait(left)? else {
                        continue; // the deadline passed: seen in time or not, above
                    };
                    io.tap_command(t_ns, &mv);
                    let cmd_ns = mv.header.stamp.to_nanos();
                    match check.check(&mv, cmd_ns) {
                        Ok(v) => {
                            let cmd_ns = cmd_ns.max(0) as u64;
                            if cmd_ns < t_ns {
                                stats.counters.late += 1;
                            }
                            if cmd_ns <= t_ns {
                                stats.command(cmd_ns, Instant::now());
                            }
                            if !got_first_command {
                                got_first_command = true;
                                io.commands.set_spin(cfg.spin_wait);
                            }
                            answered |= cmd_ns == t_ns;
                            // Hold the newest command; a late one for an earlier step must
                            // not replace it.
                            if last_cmd.is_none_or(|(s, _)| cmd_ns >= s) {
                                last_cmd = Some((cmd_ns, [v[0], v[1]]));
                            }
                        }
                        Err(reason) => {
                            stats.counters.rejected += 1;
                            tracing::warn!(%reason, "rejected motor voltage command");
                        }
                    }
                }
                if got_first_command && !answered {
                    stats.counters.missed += 1;
                }
                if credited {
                    stats.counters.cpu_lost += 1;
                }
                if Instant::now() > end.tick + Duration::from_nanos(cfg.period_ns) {
                    stats.counters.overruns += 1;
                }
                match last_cmd {
                    Some((stamp_ns, v))
                        if t_ns.saturating_sub(stamp_ns) <= cfg.command_timeout_ns =>
                    {
                        v
                    }
                    _ => {
                        if last_cmd.is_some() {
                            stats.counters.timeouts += 1;
                        }
                        [0.0; 2]
                    }
                }
            }
        };
        // Keep the state the step starts from: a failed step is reproducible from it.
        let before = stepper.state().clone();
        let outcome = match stepper.step(Command::Voltage(volts)) {
            Ok(o) => o,
            Err(e) => {
                tracing::error!(
                    state = %serde_json::to_string(&before).unwrap_or_default(),
                    hip_v = volts[0],
                    knee_v = volts[1],
                    "the step from this state with this command failed"
                );
                return Err(e.into());
            }
        };
        stats.counters.steps += 1;
        for ev in &outcome.events {
            if let Event::Liftoff { t, .. } = ev {
                tracing::debug!(t, "liftoff");
            }
        }
        for hop in &outcome.completed_hops {
            let s = stepper.state();
            let e = s.energy().electrical;
            let q1 = s.q()[0];
            let summary = hop_summary(hop, last_liftoff, (s.t, q1, e), model.boom_radius());
            io.hops.publish(summary)?;
            last_liftoff = Some(PreviousLiftoff {
                t: hop.liftoff_s.unwrap_or(s.t),
                reported: (s.t, q1, e),
            });
        }
        if last_diag.elapsed() >= Duration::from_secs(1) {
            last_diag = Instant::now();
            publish_diagnostics(io, stats, stepper, schedule)?;
        }
    }
}

/// The previous hop's liftoff, and the state `(t, q1, electrical energy)` at the end of the
/// step that reported it.
#[derive(Debug, Clone, Copy)]
struct PreviousLiftoff {
    t: f64,
    reported: (f64, f64, f64),
}

/// `now` is `(t, q1, electrical energy)` at the end of the step that completed `hop`; the cycle's
/// distance, time and energy are taken between two such reports, so they belong together.
fn hop_summary(
    hop: &HopRecord,
    previous: Option<PreviousLiftoff>,
    now: (f64, f64, f64),
    boom_radius: f64,
) -> HopSummary {
    let ns = |s: f64| stamp((s * 1e9).round().max(0.0) as u64);
    let lo = hop.liftoff_s.unwrap_or(hop.touchdown_s);
    let (mean_speed, flight, energy) = match previous {
        Some(PreviousLiftoff {
            t,
            reported: (t_rep, q1_rep, e_rep),
        }) => (
            (now.1 - q1_rep) * boom_radius / (now.0 - t_rep),
            hop.touchdown_s - t,
            now.2 - e_rep,
        ),
        None => (f64::NAN, f64::NAN, f64::NAN),
    };
    HopSummary {
        header: Header::new(ns(lo), ""),
        hop_index: hop.hop,
        touchdown_stamp: ns(hop.touchdown_s),
        liftoff_stamp: ns(lo),
        stance_duration: hop.stance_s.unwrap_or(f64::NAN),
        flight_duration: flight,
        apex_height: hop.apex_hip_height_m,
        touchdown_speed: hop.touchdown_speed_mps,
        liftoff_speed: hop.liftoff_speed_mps.unwrap_or(f64::NAN),
        mean_speed,
        peak_normal_force: hop.peak_grf_z_n,
        electrical_energy: energy,
    }
}

/// Waits up to `cap` until the subscribers have acknowledged the hop summaries and the
/// diagnostics (RustDDS patch 10): the node's last messages, before it exits.
fn acknowledged(io: &Io, cap: Duration) {
    let deadline = Instant::now() + cap;
    let acked = io.hops.wait_for_all_acked(cap)
        && io
            .diagnostics
            .wait_for_all_acked(deadline.saturating_duration_since(Instant::now()));
    if !acked {
        tracing::warn!(
            "the last hop summary or diagnostics were not acknowledged by every subscriber"
        );
    }
}

fn publish_diagnostics(
    io: &Io,
    stats: &LoopStats,
    stepper: &Stepper,
    schedule: &Schedule,
) -> Result<()> {
    let c = &stats.counters;
    let us =
        |d: Option<Duration>| d.map_or("nan".to_string(), |d| (d.as_nanos() / 1000).to_string());
    let sim_t = stepper.state().t;
    let wall = schedule.wall_elapsed().as_secs_f64();
    let kv = |k: &str, v: String| KeyValue {
        key: k.into(),
        value: v,
    };
    let level = if c.missed + c.timeouts + c.rejected > 0 {
        DiagnosticStatus::WARN
    } else {
        DiagnosticStatus::OK
    };
    io.diagnostics.publish(DiagnosticArray {
        header: Header::new(stamp(stepper.t_ns()), ""),
        status: vec![DiagnosticStatus {
            level,
            name: "hoppy_sim: stepping".into(),
            message: format!("{} steps, {} hops", c.steps, stepper.state().liftoffs),
            hardware_id: "simulator".into(),
            values: vec![
                kv("steps", c.steps.to_string()),
                kv("hops", stepper.state().liftoffs.to_string()),
                kv("sim_time_s", format!("{sim_t:.9}")),
                kv("real_time_factor", format!("{:.2}", sim_t / wall.max(1e-9))),
                kv("missed_commands", c.missed.to_string()),
                kv("late_commands", c.late.to_string()),
                kv("rejected_commands", c.rejected.to_string()),
                kv("command_timeouts", c.timeouts.to_string()),
                kv("resent_samples", c.resends.to_string()),
                kv("overruns", c.overruns.to_string()),
                // Realtime: steps given more wall time because the simulator's CPU was
                // taken from it while it waited (steal time, a stop).
                kv("cpu_lost_steps", c.cpu_lost.to_string()),
                // Realtime: how often, and for how long in all, the loop was so far behind
                // the wall clock that it dropped the backlog (the world paused).
                kv("slips", schedule.slips().to_string()),
                kv(
                    "slipped_s",
                    format!("{:.3}", schedule.slipped().as_secs_f64()),
                ),
                kv("finished", stats.stopped.is_some().to_string()),
                // Boom arc from yaw zero: the mean speed is distance_m / sim_time_s.
                kv(
                    "distance_m",
                    format!("{:.9}", stepper.state().q()[0] * stats.boom_radius),
                ),
                // Drawn by both motors since the start (J), as the in-process summary uses.
                kv(
                    "electrical_energy_j",
                    format!("{:.9}", stepper.state().energy().electrical),
                ),
                // A hip near the floor (or, in reference mode, below it): the robot fell,
                // see HopTracker::lowest_hip_height.
                kv(
                    "lowest_hip_height_m",
                    format!("{:.9}", stepper.lowest_hip_height()),
                ),
                kv(
                    "loop_rate",
                    stats
                        .loop_rate(stepper.t_ns())
                        .map_or("nan".into(), |r| format!("{r:.2}")),
                ),
                kv("latency_samples", stats.latency.count().to_string()),
                kv("latency_p50_us", us(stats.latency.percentile(0.5))),
                kv("latency_p99_us", us(stats.latency.percentile(0.99))),
                kv("latency_max_us", us(stats.latency.max())),
            ],
        }],
    })?;
    Ok(())
}
