//! [`NodeBuilder`] and [`Node`]: a ROS 2 node built from the command line and the
//! environment, with typed publishers and subscriptions, parameters served to `ros2 param`,
//! the ROS clock, `/rosout` logging and clean shutdown.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

use hoppy_msgs::rcl_interfaces::{self as rcl, ParameterEvent};
use hoppy_msgs::rosgraph_msgs::Clock as ClockMsg;
use hoppy_msgs::{RosMessage, RosService};
use ros2_client::{MessageInfo, Name, NodeName, NodeOptions, QosProfile, ServiceMapping};

use crate::args::{ParamSource, RosArgs};
use crate::clock::Clock;
use crate::deadline::DeadlineTimer;
use crate::env::RosEnv;
use crate::names::NodeNames;
use crate::param_value::{ParamKind, ParamValue};
use crate::params::{Overrides, Param, ParamDecl, ParamStore};
use crate::params_file::ParamsFile;
use crate::shutdown::Shutdown;
use crate::spin_backoff;
use crate::wire::{message_type_name, Wire};
use crate::{qos, Result, RosError};

/// The environment variable that selects the service mapping (`cyclone`, the default, as
/// rmw_cyclonedds uses; or `enhanced`, as rmw_fastrtps uses).
pub const SERVICE_MAPPING_ENV: &str = "HOPPY_SERVICE_MAPPING";

fn dds_err(what: impl Into<String>, e: impl std::fmt::Debug) -> RosError {
    RosError::Dds {
        what: what.into(),
        reason: format!("{e:?}"),
    }
}

/// Builds a [`Node`].
#[derive(Debug, Clone)]
pub struct NodeBuilder {
    name: String,
    namespace: String,
    args: RosArgs,
    env: Option<RosEnv>,
    logging: bool,
    signals: bool,
    mock_clock: Option<Clock>,
}

impl NodeBuilder {
    /// Parses `args` (as `std::env::args()` gives them) for `--ros-args`; `name` is the
    /// node's default name (`-r __node:=…` renames it).
    ///
    /// ```
    /// let b = hoppy_ros::NodeBuilder::from_args(["prog", "--ros-args", "-r", "__node:=x", "--", "--fast"], "sim")?;
    /// assert_eq!(b.user_args(), ["prog", "--fast"]);
    /// # Ok::<(), hoppy_ros::RosError>(())
    /// ```
    pub fn from_args<I, S>(args: I, name: &str) -> Result<NodeBuilder>
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        Ok(NodeBuilder {
            name: name.to_string(),
            namespace: "/".into(),
            args: RosArgs::parse(args)?,
            env: None,
            logging: true,
            signals: true,
            mock_clock: None,
        })
    }

    /// A node without command-line arguments.
    pub fn new(name: &str) -> NodeBuilder {
        NodeBuilder {
            name: name.to_string(),
            namespace: "/".into(),
            args: RosArgs::default(),
            env: None,
            logging: true,
            signals: true,
            mock_clock: None,
        }
    }

    /// The arguments that were not ROS arguments (program name first), for clap.
    pub fn user_args(&self) -> &[String] {
        &self.args.user_args
    }

    /// The parsed ROS arguments.
    pub fn ros_args(&self) -> &RosArgs {
        &self.args
    }

    /// Default namespace (before `__ns` remaps); `/` if not called.
    pub fn namespace(mut self, ns: &str) -> Self {
        self.namespace = ns.to_string();
        self
    }

    /// Uses this environment instead of the process one.
    pub fn env(mut self, env: RosEnv) -> Self {
        self.env = Some(env);
        self
    }

    /// Whether to install the process-wide `tracing` subscriber (stdout + `/rosout`);
    /// default true. The first node of a process that asks wins.
    pub fn logging(mut self, on: bool) -> Self {
        self.logging = on;
        self
    }

    /// Whether SIGINT/SIGTERM request shutdown of this node; default true.
    pub fn handle_signals(mut self, on: bool) -> Self {
        self.signals = on;
        self
    }

    /// Uses a mock clock instead of the ROS clock (tests).
    pub fn mock_clock(mut self, clock: Clock) -> Self {
        self.mock_clock = Some(clock);
        self
    }

    fn overrides(&self, names: &NodeNames) -> Result<Overrides> {
        let fqn = names.fully_qualified();
        let mut out = HashMap::new();
        for source in &self.args.params {
            match source {
                ParamSource::File(path) => {
                    for (k, v) in ParamsFile::load(path)?.for_node(&fqn) {
                        out.insert(k, v);
                    }
                }
                ParamSource::Override(o) => {
                    if o.node
                        .as_deref()
                        .is_none_or(|n| n == names.base() || n == self.name)
                    {
                        out.insert(o.name.clone(), o.value.clone());
                    }
                }
            }
        }
        Ok(out)
    }

    /// Creates the DDS participant and the node, declares `use_sim_time`, starts the
    /// background thread that serves the parameter services and `/clock`.
    pub fn build(self) -> Result<Node> {
        crate::cdr::register_fast_codecs();
        let env = match &self.env {
            Some(e) => e.clone(),
            None => RosEnv::from_env()?,
        };
        let names = NodeNames::new(&self.name, &self.namespace, &self.args.remaps)?;
        let overrides = self.overrides(&names)?;
        let shutdown = if self.signals {
            Shutdown::install_signal_handlers()?
        } else {
            Shutdown::new()
        };
        if self.logging {
            crate::logging::init(&self.args, names.base());
        }
        if !env.static_peers.is_empty() {
            match env.range {
                crate::env::DiscoveryRange::Off => tracing::warn!(
                    peers = ?env.static_peers,
                    "ROS_STATIC_PEERS is ignored with ROS_AUTOMATIC_DISCOVERY_RANGE=OFF"
                ),
                _ => tracing::info!(
                    peers = ?env.static_peers,
                    "announcing this node to ROS_STATIC_PEERS by unicast discovery"
                ),
            }
        }
        let mapping = match std::env::var(SERVICE_MAPPING_ENV).ok().as_deref() {
            None | Some("") | Some("cyclone") => ServiceMapping::Cyclone,
            Some("enhanced") => ServiceMapping::Enhanced,
            Some(other) => {
                return Err(RosError::BadEnvironment {
                    name: SERVICE_MAPPING_ENV.into(),
                    value: other.into(),
                    reason: "expected cyclone or enhanced".into(),
                })
            }
        };

        crate::wire::announce_graph_hashes();
        let participant = env
            .participant_builder()
            .build()
            .map_err(|e| dds_err("domain participant", e))?;
        let context = ros2_client::Context::from_domain_participant(participant.clone())
            .map_err(|e| dds_err("context", e))?;
        let node_name =
            NodeName::new(names.namespace(), names.base()).map_err(|e| dds_err("node name", e))?;
        let options = NodeOptions::new()
            .enable_rosout(false)
            .start_parameter_services(false);
        let ros_node = context
            .new_node(node_name, options)
            .map_err(|e| dds_err("node", e))?;

        let clock = self.mock_clock.clone().unwrap_or_else(|| Clock::ros(false));
        let sim = matches!(overrides.get("use_sim_time"), Some(ParamValue::Bool(true)));
        let stamp_clock = clock.clone();
        let params = ParamStore::with_stamp(
            &names.fully_qualified(),
            overrides,
            Box::new(move || stamp_clock.now()),
        );
        // Switching use_sim_time on live needs the /clock subscription, made only at start-up.
        let use_sim_time = params.declare(
            ParamDecl::new("use_sim_time", false)
                .description("use /clock (rosgraph_msgs/Clock) instead of the wall clock")
                .validate(move |on| {
                    if *on && !sim {
                        Err("use_sim_time can only be enabled at start-up \
                             (--ros-args -p use_sim_time:=true)"
                            .into())
                    } else {
                        Ok(())
                    }
                }),
        )?;
        clock.set_use_sim_time(sim);
        let allowed = crate::scheduling::allowed_cpus()?;
        let cpu_affinity = params
            .declare(
                ParamDecl::new("cpu_affinity", Vec::<i64>::new())
                    .description(
                        "CPUs this node's process runs on, every thread of it (DDS included); \
                         empty: wherever the kernel schedules it",
                    )
                    .constraints("CPUs this process may run on; set at start-up only")
                    .read_only()
                    .validate(move |cpus| crate::scheduling::check(cpus, &allowed)),
            )?
            .get();
        if !cpu_affinity.is_empty() {
            // Checked against the allowed CPUs by the declaration.
            let cpus: Vec<usize> = cpu_affinity.iter().map(|&c| c as usize).collect();
            let threads = crate::scheduling::pin_process(&cpus)?;
            tracing::info!(?cpus, threads, "process pinned (cpu_affinity)");
        }
        let policy = params
            .declare(
                ParamDecl::new("scheduling_policy", "other".to_string())
                    .description(
                        "Linux scheduling policy of every thread of this node's process: \
                         other (the default), batch (a woken thread does not preempt \
                         the one running: for a lockstep loop on one CPU) or fifo[:PRIORITY] \
                         (SCHED_FIFO, real-time, priority 1-99, default 50: for a loop that \
                         blocks between periods, not one that polls)",
                    )
                    .constraints(
                        "other, batch, fifo or fifo:1..99; fifo needs root or RLIMIT_RTPRIO \
                         (ulimit -r); set at start-up only",
                    )
                    .read_only()
                    .validate(|p| p.parse::<crate::scheduling::Policy>().map(|_| ())),
            )?
            .get();
        // Checked by the declaration; `other` is what every thread has already.
        match policy.parse::<crate::scheduling::Policy>() {
            Ok(crate::scheduling::Policy::Other) | Err(_) => {}
            Ok(p) => {
                let threads = crate::scheduling::set_policy(p)?;
                tracing::info!(threads, policy = ?p, "scheduling policy set");
            }
        }
        let nice = params
            .declare(
                ParamDecl::new("nice", 0_i64)
                    .description(
                        "nice value of every thread of this node's process: below 0 a larger \
                         share of the CPU against other work (a realtime loop on a busy \
                         machine); 0 leaves the value the process started with",
                    )
                    .constraints(
                        "-20 to 19; below the current value needs root or RLIMIT_NICE \
                         (ulimit -e); set at start-up only",
                    )
                    .range(-20, 19, 1)
                    .read_only(),
            )?
            .get();
        if nice != 0 {
            // In range by the declaration.
            let threads = crate::scheduling::set_nice(nice as i32)?;
            tracing::info!(nice, threads, "nice value set");
        }

        let mut node = Node {
            names,
            env,
            args: self.args,
            ros_node,
            context,
            participant,
            params,
            clock,
            shutdown,
            spin: None,
            use_sim_time,
        };
        let spin = node.start_spin(mapping, sim)?;
        node.spin = Some(spin);
        if let Some(publisher) = node.rosout_publisher()? {
            crate::logging::attach_rosout(node.names.base(), publisher);
        }
        tracing::info!(
            node = %node.fully_qualified_name(),
            domain = node.env.domain_id,
            range = ?node.env.range,
            use_sim_time = sim,
            "node started"
        );
        Ok(node)
    }
}

/// A publisher of `T` on one topic.
pub struct Publisher<T: RosMessage> {
    inner: ros2_client::Publisher<T>,
    topic: String,
    sent: AtomicU64,
    failed: AtomicU64,
    yield_after: AtomicBool,
}

impl<T: RosMessage> Publisher<T> {
    /// Publishes `msg`. Errors (e.g. a full reliable send window) are counted and returned.
    pub fn publish(&self, msg: T) -> Result<()> {
        let yield_after = self.yield_after.load(Ordering::Relaxed);
        if yield_after {
            // A direct send yields right after its sendto (RustDDS patch 25), before the
            // message is dropped and the calls return.
            rustdds::arm_yield_after_direct_send();
        }
        let published = self.inner.publish(msg);
        // Still armed: the sample did not leave through a direct send; yield here.
        if yield_after && rustdds::disarm_yield_after_direct_send() && published.is_ok() {
            std::thread::yield_now();
        }
        match published {
            Ok(()) => {
                self.sent.fetch_add(1, Ordering::Relaxed);
                Ok(())
            }
            Err(e) => {
                self.failed.fetch_add(1, Ordering::Relaxed);
                Err(RosError::Publish {
                    topic: self.topic.clone(),
                    reason: format!("{e:?}"),
                })
            }
        }
    }

    /// With `true`, each successful [`Self::publish`] ends by yielding the CPU
    /// (`sched_yield`). For a process that polls on the same CPU as the subscriber that answers
    /// (the ping-pong bench's fastest pair): the subscriber runs as soon as the datagram is
    /// sent, instead of after the rest of this thread's round (the listener's return, the
    /// event loop's bookkeeping), which a raw UDP pair does not have. A sample sent straight
    /// from this thread (RustDDS's direct send) yields right after its `sendto`, before the
    /// message is dropped; one sent through the event loop yields when `publish` returns. A
    /// thread with the CPU to itself pays one syscall. Off by default; the nodes do not use it.
    pub fn set_yield_after_publish(&self, on: bool) {
        self.yield_after.store(on, Ordering::Relaxed);
    }

    /// Waits up to `timeout` until every matched reliable subscriber has acknowledged every
    /// sample published so far (rclcpp's `wait_for_all_acked`), asking them at once (RustDDS
    /// patch 10). True when acknowledged, at once without reliable subscribers or for a
    /// best-effort publisher; false on timeout. For a last message before a node exits: the
    /// node stays only as long as delivery needs, not a fixed linger.
    pub fn wait_for_all_acked(&self, timeout: Duration) -> bool {
        rustdds::wait_for_acknowledgments(self.inner.guid(), timeout).unwrap_or(true)
    }

    /// The resolved topic name.
    pub fn topic(&self) -> &str {
        &self.topic
    }

    /// Samples published successfully.
    pub fn sent(&self) -> u64 {
        self.sent.load(Ordering::Relaxed)
    }

    /// Publish calls that failed.
    pub fn failed(&self) -> u64 {
        self.failed.load(Ordering::Relaxed)
    }
}

/// A subscription to `T` on one topic, with its own wait.
pub struct Subscription<T: RosMessage> {
    inner: ros2_client::Subscription<T>,
    topic: String,
    poll: Mutex<mio::Poll>,
    /// Wakes the poll at the deadline to the microsecond (mio rounds to milliseconds).
    timer: Option<DeadlineTimer>,
    received: AtomicU64,
    errors: AtomicU64,
    spin_ns: AtomicU64,
}

/// Waits shorter than this get the deadline timer. mio rounds a poll's timeout up to whole
/// milliseconds, which is no matter for a longer wait (a 20 ms lockstep resend wait ending at
/// 21 ms), and arming the timer is a syscall on every wait of every lockstep step.
const PRECISE_WAIT_BELOW: Duration = Duration::from_millis(10);

const SUB_TOKEN: mio::Token = mio::Token(0);
const TIMER_TOKEN: mio::Token = mio::Token(1);

impl<T: RosMessage> Subscription<T> {
    /// Takes the next sample, if one is waiting (never blocks).
    pub fn take(&self) -> Result<Option<T>> {
        Ok(self.take_with_info()?.map(|(m, _)| m))
    }

    /// Takes the next sample with its DDS metadata (source timestamp, writer).
    pub fn take_with_info(&self) -> Result<Option<(T, MessageInfo)>> {
        match self.inner.take() {
            Ok(Some(x)) => {
                self.received.fetch_add(1, Ordering::Relaxed);
                Ok(Some(x))
            }
            Ok(None) => Ok(None),
            Err(e) => {
                self.errors.fetch_add(1, Ordering::Relaxed);
                Err(RosError::Take {
                    topic: self.topic.clone(),
                    reason: format!("{e:?}"),
                })
            }
        }
    }

    /// Takes every waiting sample and returns the newest (older ones are dropped).
    pub fn take_latest(&self) -> Result<Option<T>> {
        let mut last = None;
        while let Some(m) = self.take()? {
            last = Some(m);
        }
        Ok(last)
    }

    /// Waits up to `timeout` for a sample (blocking on the DDS reader's event, no polling
    /// loop). Returns `Ok(None)` on timeout: a wait under 10 ms at the deadline to within the
    /// scheduler's wake-up latency (a timerfd, not the poll's whole-millisecond timeout), a
    /// longer one up to a millisecond after it.
    pub fn wait(&self, timeout: Duration) -> Result<Option<T>> {
        Ok(self.wait_with_info(timeout)?.map(|(m, _)| m))
    }

    /// Makes [`Self::wait`] poll for up to `spin` before blocking: for a reply expected
    /// within tens of microseconds (lockstep loops, ping-pong) this saves the wake-up of the
    /// waiting thread, at the cost of a busy core for at most `spin` per wait. Default 0.
    ///
    /// The polling loop yields the core between two looks (`sched_yield`), so the DDS
    /// threads that deliver the sample are not starved on a machine with few cores. When a
    /// yield gives the core away for a time slice (another process is busy on it, even at
    /// `nice 19`), the poller would queue behind it while a blocked thread is woken ahead of
    /// it: that wait blocks, and when it happens twice in a short while the waiting thread's
    /// next waits block without polling for a while (`spin_backoff`; one back-off per
    /// thread, whatever it waits for).
    pub fn set_spin(&self, spin: Duration) {
        let ns = u64::try_from(spin.as_nanos()).unwrap_or(u64::MAX);
        self.spin_ns.store(ns, Ordering::Relaxed);
    }

    /// [`Self::wait`] with metadata.
    pub fn wait_with_info(&self, timeout: Duration) -> Result<Option<(T, MessageInfo)>> {
        let start = std::time::Instant::now();
        let deadline = start + timeout;
        let spin = Duration::from_nanos(self.spin_ns.load(Ordering::Relaxed)).min(timeout);
        if !spin.is_zero() && spin_backoff::may_spin(start) {
            while start.elapsed() < spin {
                if let Some(x) = self.take_with_info()? {
                    return Ok(Some(x));
                }
                let before = std::time::Instant::now();
                if spin_backoff::contended_yield(|| before.elapsed() > spin_backoff::YIELD_LIMIT) {
                    // This wait blocks now; the back-off decides about the next ones.
                    spin_backoff::contended(std::time::Instant::now());
                    break;
                }
            }
        }
        let mut events = mio::Events::with_capacity(4);
        loop {
            if let Some(x) = self.take_with_info()? {
                return Ok(Some(x));
            }
            let left = deadline.saturating_duration_since(std::time::Instant::now());
            if left.is_zero() {
                return Ok(None);
            }
            if let Some(t) = self.timer.as_ref().filter(|_| left < PRECISE_WAIT_BELOW) {
                // Without it a sub-millisecond wait sleeps a whole millisecond.
                let _ = t.arm(left);
            }
            let mut poll = self.poll.lock().unwrap_or_else(|e| e.into_inner());
            match poll.poll(&mut events, Some(left)) {
                Ok(()) => {
                    if let Some(t) = &self.timer {
                        if events.iter().any(|e| e.token() == TIMER_TOKEN) {
                            t.clear();
                        }
                    }
                }
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => {
                    return Err(RosError::Io {
                        what: format!("waiting on {}", self.topic),
                        source: e,
                    })
                }
            }
        }
    }

    /// The resolved topic name.
    pub fn topic(&self) -> &str {
        &self.topic
    }

    /// The DDS reader's GUID.
    pub(crate) fn guid(&self) -> rustdds::GUID {
        self.inner.guid()
    }

    /// Hands every sample to `on_sample` on the DDS event loop's thread instead of being
    /// waited on: see [`crate::listener`].
    pub fn into_listener<F>(self, on_sample: F) -> crate::listener::Listener<T>
    where
        T: 'static,
        F: FnMut(T, MessageInfo) + Send + 'static,
    {
        crate::listener::Listener::new(self, on_sample)
    }

    /// Samples taken.
    pub fn received(&self) -> u64 {
        self.received.load(Ordering::Relaxed)
    }

    /// Samples that could not be decoded.
    pub fn errors(&self) -> u64 {
        self.errors.load(Ordering::Relaxed)
    }
}

struct SpinThread {
    stop: Arc<AtomicBool>,
    waker: Arc<mio::Waker>,
    handle: Option<JoinHandle<()>>,
}

/// A running ROS 2 node.
pub struct Node {
    names: NodeNames,
    env: RosEnv,
    args: RosArgs,
    ros_node: ros2_client::Node,
    #[allow(dead_code)] // keeps the participant alive
    context: ros2_client::Context,
    participant: rustdds::DomainParticipant,
    params: Arc<ParamStore>,
    clock: Clock,
    shutdown: Shutdown,
    spin: Option<SpinThread>,
    use_sim_time: Param<bool>,
}

impl std::fmt::Debug for Node {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Node")
            .field("name", &self.fully_qualified_name())
            .field("domain_id", &self.env.domain_id)
            .finish()
    }
}

impl Node {
    /// Final base name.
    pub fn name(&self) -> &str {
        self.names.base()
    }

    /// Final namespace.
    pub fn namespace(&self) -> &str {
        self.names.namespace()
    }

    /// `/ns/name`.
    pub fn fully_qualified_name(&self) -> String {
        self.names.fully_qualified()
    }

    /// Name resolution and remapping for this node.
    pub fn names(&self) -> &NodeNames {
        &self.names
    }

    /// Arguments outside `--ros-args` (program name first), for clap.
    pub fn user_args(&self) -> &[String] {
        &self.args.user_args
    }

    /// The ROS environment in use.
    pub fn env(&self) -> &RosEnv {
        &self.env
    }

    /// The node's clock (wall or `/clock`, as `use_sim_time` says).
    pub fn clock(&self) -> Clock {
        self.clock.clone()
    }

    /// The shutdown flag (SIGINT/SIGTERM set it unless disabled in the builder).
    pub fn shutdown(&self) -> Shutdown {
        self.shutdown.clone()
    }

    /// After each datagram of user traffic, the node's DDS event loop polls its sockets for
    /// `spin` before it blocks again (RustDDS patch 12), yielding between looks: a sample
    /// that arrives meanwhile is read at once instead of waking a blocked thread. Zero (the default)
    /// blocks at once. Costs CPU time while the loop's traffic keeps coming; meant for a
    /// node answering a steady stream in a [`Subscription::into_listener`] listener.
    pub fn set_event_loop_spin(&self, spin: Duration) {
        self.participant.set_event_loop_spin(spin);
    }

    /// Whether shutdown was requested.
    pub fn shutdown_requested(&self) -> bool {
        self.shutdown.is_requested()
    }

    /// The parameter store.
    pub fn params(&self) -> &Arc<ParamStore> {
        &self.params
    }

    /// The `use_sim_time` parameter.
    pub fn use_sim_time(&self) -> &Param<bool> {
        &self.use_sim_time
    }

    /// Declares a parameter (start-up values from `-p` / `--params-file` apply); it is then
    /// visible to `ros2 param` and announced on `/parameter_events`.
    pub fn declare_param<T: ParamKind>(&self, decl: ParamDecl<T>) -> Result<Param<T>> {
        let p = self.params.declare(decl)?;
        self.wake_spin();
        Ok(p)
    }

    /// Sets parameters from code, with the same checks as a remote set.
    pub fn set_params(&self, values: &[(String, ParamValue)]) -> Vec<rcl::SetParametersResult> {
        let r = self.params.set(values);
        self.wake_spin();
        r
    }

    fn wake_spin(&self) {
        if let Some(s) = &self.spin {
            let _ = s.waker.wake();
        }
    }

    fn topic_name(&self, topic: &str) -> Result<Name> {
        let resolved = self.names.resolve_topic(topic)?;
        Name::parse(&resolved).map_err(|e| RosError::InvalidName {
            name: resolved,
            reason: format!("{e:?}"),
        })
    }

    /// A publisher of `T` on `topic` (resolved and remapped like rcl does).
    pub fn publisher<T: RosMessage>(
        &mut self,
        topic: &str,
        qos: QosProfile,
    ) -> Result<Publisher<T>> {
        let name = self.topic_name(topic)?;
        crate::wire::announce_type_hash::<T>();
        let dds_topic = self
            .ros_node
            .create_topic(&name, message_type_name::<T>(), &qos)
            .map_err(|e| dds_err(format!("topic {name}"), e))?;
        let inner = self
            .ros_node
            .create_publisher::<T>(&dds_topic, Some(qos))
            .map_err(|e| dds_err(format!("publisher on {name}"), e))?;
        Ok(Publisher {
            inner,
            topic: name.to_string(),
            sent: AtomicU64::new(0),
            failed: AtomicU64::new(0),
            yield_after: AtomicBool::new(false),
        })
    }

    /// A subscription to `T` on `topic`.
    pub fn subscription<T: RosMessage>(
        &mut self,
        topic: &str,
        qos: QosProfile,
    ) -> Result<Subscription<T>> {
        let name = self.topic_name(topic)?;
        crate::wire::announce_type_hash::<T>();
        let dds_topic = self
            .ros_node
            .create_topic(&name, message_type_name::<T>(), &qos)
            .map_err(|e| dds_err(format!("topic {name}"), e))?;
        let mut inner = self
            .ros_node
            .create_subscription::<T>(&dds_topic, Some(qos))
            .map_err(|e| dds_err(format!("subscription on {name}"), e))?;
        let io = |e| RosError::Io {
            what: format!("registering the subscription on {name}"),
            source: e,
        };
        let poll = mio::Poll::new().map_err(io)?;
        poll.registry()
            .register(&mut inner, SUB_TOKEN, mio::Interest::READABLE)
            .map_err(io)?;
        // Without a timerfd (never on Linux) waits fall back to millisecond precision.
        let timer = DeadlineTimer::new().ok().filter(|t| {
            let fd = t.raw_fd();
            poll.registry()
                .register(
                    &mut mio::unix::SourceFd(&fd),
                    TIMER_TOKEN,
                    mio::Interest::READABLE,
                )
                .is_ok()
        });
        Ok(Subscription {
            inner,
            topic: name.to_string(),
            poll: Mutex::new(poll),
            timer,
            received: AtomicU64::new(0),
            errors: AtomicU64::new(0),
            spin_ns: AtomicU64::new(0),
        })
    }

    fn rosout_publisher(&mut self) -> Result<Option<Publisher<rcl::Log>>> {
        if self.args.rosout_logs == Some(false) {
            return Ok(None);
        }
        self.publisher::<rcl::Log>("/rosout", qos::ROSOUT).map(Some)
    }

    fn server<S: RosService>(
        &mut self,
        mapping: ServiceMapping,
        service: &str,
    ) -> Result<crate::spin::Srv<S>>
    where
        S::Request: Clone,
    {
        let fq = self.fully_qualified_name();
        let name = Name::new(&fq, service).map_err(|e| dds_err(service, e))?;
        crate::wire::announce_service_hash::<S>();
        let type_name = ros2_client::ServiceTypeName::new(
            S::TYPE_NAME.split('/').next().unwrap_or_default(),
            S::TYPE_NAME.rsplit('/').next().unwrap_or_default(),
        );
        self.ros_node
            .create_server::<Wire<S::Request>, Wire<S::Response>>(
                mapping,
                &name,
                &type_name,
                qos::SERVICES,
                qos::SERVICES,
            )
            .map_err(|e| dds_err(format!("service {fq}/{service}"), e))
    }

    fn start_spin(&mut self, mapping: ServiceMapping, sim: bool) -> Result<SpinThread> {
        use crate::spin::{ParamServers, Spin};
        let servers = ParamServers {
            participant: rustdds::RTPSEntity::guid(&self.participant),
            node: self.fully_qualified_name(),
            list: self.server::<rcl::ListParameters>(mapping, "list_parameters")?,
            get: self.server::<rcl::GetParameters>(mapping, "get_parameters")?,
            set: self.server::<rcl::SetParameters>(mapping, "set_parameters")?,
            set_atomically: self
                .server::<rcl::SetParametersAtomically>(mapping, "set_parameters_atomically")?,
            describe: self.server::<rcl::DescribeParameters>(mapping, "describe_parameters")?,
            types: self.server::<rcl::GetParameterTypes>(mapping, "get_parameter_types")?,
        };
        let events =
            self.publisher::<ParameterEvent>("/parameter_events", qos::PARAMETER_EVENTS)?;
        let clock_sub = if sim {
            let name = self.topic_name("/clock")?;
            crate::wire::announce_type_hash::<ClockMsg>();
            let topic = self
                .ros_node
                .create_topic(&name, message_type_name::<ClockMsg>(), &qos::CLOCK)
                .map_err(|e| dds_err("topic /clock", e))?;
            Some(
                self.ros_node
                    .create_subscription::<ClockMsg>(&topic, Some(qos::CLOCK))
                    .map_err(|e| dds_err("subscription on /clock", e))?,
            )
        } else {
            None
        };
        let stop = Arc::new(AtomicBool::new(false));
        let spin = Spin::new(
            servers,
            events,
            clock_sub,
            Arc::clone(&self.params),
            self.clock.clone(),
            self.use_sim_time.clone(),
            Arc::clone(&stop),
        )?;
        let waker = spin.waker();
        self.shutdown.add_waker(Arc::clone(&waker));
        let handle = std::thread::Builder::new()
            .name(format!("{}-spin", self.names.base()))
            .spawn(move || spin.run())
            .map_err(|e| RosError::Io {
                what: "starting the node's service thread".into(),
                source: e,
            })?;
        Ok(SpinThread {
            stop,
            waker,
            handle: Some(handle),
        })
    }
}

impl Drop for Node {
    fn drop(&mut self) {
        if let Some(mut s) = self.spin.take() {
            s.stop.store(true, Ordering::Release);
            let _ = s.waker.wake();
            if let Some(h) = s.handle.take() {
                let _ = h.join();
            }
        }
        crate::logging::detach_rosout(self.names.base());
    }
}
