//! `hoppy record`: a rosbag2 recorder for the HOPPY topics, and the recorder `hoppy run` uses.
//!
//! Subscribes to the known HOPPY topics (their types are compiled in: no dynamic types), and
//! writes every message as CDR into a Jazzy-layout bag (MCAP storage) on the recorder's own
//! thread, so recording never stalls the nodes it listens to.
//!
//! In `hoppy run` the simulator's 1 kHz topics ([`TAPPED`]) come instead through the
//! simulator's recording tap (`hoppy_ros::tap`, a Unix socket): a DDS reader of each of them
//! would be one more reliable reader of every sample, which delays the loop (measured, README).

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::TryRecvError;
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use clap::Args;
use hoppy_bag::{BagWriter, Compression, QosProfile, TopicInfo, WriterOptions};
use hoppy_ros::cdr::to_cdr;
use hoppy_ros::msgs::diagnostic_msgs::DiagnosticArray;
use hoppy_ros::msgs::rosgraph_msgs::Clock;
use hoppy_ros::msgs::sensor_msgs::JointState;
use hoppy_ros::msgs::std_msgs;
use hoppy_ros::msgs::tf2_msgs::TFMessage;
use hoppy_ros::msgs::{Contact, HopSummary, MotorVoltage, RosMessage};
use hoppy_ros::{qos, Node, Subscription};

use crate::tap_source::{TapFeed, TapSource, TAPPED};

/// Arguments of `hoppy record`.
#[derive(Debug, Args)]
pub struct RecordArgs {
    /// Bag directory to create (default: `rosbag2_<unix time>`).
    #[arg(short = 'o', long)]
    pub output: Option<PathBuf>,
    /// Record every known topic (the default when no topic is named).
    #[arg(short = 'a', long)]
    pub all: bool,
    /// Topics to record.
    pub topics: Vec<String>,
    /// Chunk compression: none, zstd or lz4.
    #[arg(long, default_value = "none")]
    pub compression: String,
    /// Split into a new storage file after this many bytes.
    #[arg(long)]
    pub max_bag_size: Option<u64>,
    /// Split into a new storage file after this many seconds.
    #[arg(long)]
    pub max_bag_duration: Option<f64>,
    /// Stop after this many seconds (default: until Ctrl-C).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Stamp messages with the simulated time of `/clock` instead of the wall clock.
    #[arg(long)]
    pub use_sim_time: bool,
    /// Take /joint_states, /contact, /clock, /tf and /motor_voltage from a simulator's
    /// recording tap, listening on this Unix socket (the simulator's `tap_socket` parameter),
    /// instead of reading them over DDS; log times are then the simulated time. Empty: none.
    #[arg(long, value_name = "SOCKET")]
    pub tap: Option<PathBuf>,
}

/// A subscription that turns its messages into bag records.
trait Tap: Send {
    fn topic(&self) -> &str;
    /// Writes every waiting message; returns how many.
    fn drain(&mut self, bag: &mut BagWriter, now_ns: &dyn Fn() -> u64) -> Result<usize>;
}

struct TypedTap<T: RosMessage> {
    sub: Subscription<T>,
    topic: String,
}

impl<T: RosMessage> Tap for TypedTap<T> {
    fn topic(&self) -> &str {
        &self.topic
    }
    fn drain(&mut self, bag: &mut BagWriter, now_ns: &dyn Fn() -> u64) -> Result<usize> {
        let mut n = 0;
        while let Some((msg, info)) = self.sub.take_with_info()? {
            let cdr = to_cdr(&msg)?;
            let log = now_ns();
            let publish = info
                .source_timestamp()
                .map(|t| t.to_nanos().max(0) as u64)
                .unwrap_or(log);
            bag.write_with_publish_time(&self.topic, log, publish, &cdr)?;
            n += 1;
        }
        Ok(n)
    }
}

/// The topics `hoppy record` knows, with their types and the QoS to read them with.
const KNOWN: [(&str, &str); 10] = [
    ("/joint_states", "sensor_msgs/msg/JointState"),
    ("/contact", "hoppy_msgs/msg/Contact"),
    ("/motor_voltage", "hoppy_msgs/msg/MotorVoltage"),
    ("/clock", "rosgraph_msgs/msg/Clock"),
    ("/robot_description", "std_msgs/msg/String"),
    ("/tf", "tf2_msgs/msg/TFMessage"),
    ("/hop_summary", "hoppy_msgs/msg/HopSummary"),
    ("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray"),
    ("/cmd_speed", "std_msgs/msg/Float64"),
    ("/controller/fx_peak", "std_msgs/msg/Float64"),
];

fn offered_qos(topic: &str) -> Vec<QosProfile> {
    match topic {
        "/robot_description" => vec![QosProfile::transient_local()],
        "/clock" => vec![QosProfile::best_effort()],
        _ => vec![QosProfile::reliable()],
    }
}

/// Registers `topic` in the bag, and subscribes to it unless its samples come from a tap.
fn tap<T: RosMessage>(
    node: &mut Node,
    bag: &mut BagWriter,
    topic: &str,
    reader_qos: ros2_client::QosProfile,
    from_tap: bool,
) -> Result<Option<Box<dyn Tap>>> {
    let info = TopicInfo::new(topic, T::TYPE_NAME, T::full_definition()?)
        .with_qos(offered_qos(topic))
        .with_type_hash(T::type_hash()?);
    bag.add_topic(info)?;
    if from_tap {
        return Ok(None);
    }
    let sub = node.subscription::<T>(topic, reader_qos)?;
    Ok(Some(Box::new(TypedTap {
        sub,
        topic: topic.to_string(),
    })))
}

fn open_tap(
    node: &mut Node,
    bag: &mut BagWriter,
    topic: &str,
    from_tap: bool,
) -> Result<Option<Box<dyn Tap>>> {
    // Readers: reliable where our writers are reliable (nothing lost on loopback), best effort
    // for /clock, transient local for the latched description.
    match topic {
        "/joint_states" => tap::<JointState>(node, bag, topic, qos::RECORDER_STREAM, from_tap),
        "/contact" => tap::<Contact>(node, bag, topic, qos::RECORDER_STREAM, from_tap),
        "/motor_voltage" => tap::<MotorVoltage>(node, bag, topic, qos::RECORDER_STREAM, from_tap),
        "/clock" => tap::<Clock>(node, bag, topic, qos::CLOCK, from_tap),
        "/robot_description" => tap::<std_msgs::String>(node, bag, topic, qos::LATCHED, from_tap),
        "/tf" => tap::<TFMessage>(node, bag, topic, qos::TF, from_tap),
        "/hop_summary" => tap::<HopSummary>(node, bag, topic, qos::DEFAULT, from_tap),
        "/diagnostics" => tap::<DiagnosticArray>(node, bag, topic, qos::DEFAULT, from_tap),
        "/cmd_speed" | "/controller/fx_peak" => {
            tap::<std_msgs::Float64>(node, bag, topic, qos::DEFAULT, from_tap)
        }
        other => bail!(
            "cannot record `{other}`: its type is not known to hoppy record (known: {})",
            KNOWN.map(|(t, _)| t).join(", ")
        ),
    }
}

/// The recorder's end of a recording tap.
struct TapInput {
    feed: TapFeed,
    /// The tap's stream ended.
    ended: bool,
    topics: Vec<String>,
    /// Tapped topics not being recorded (already reported).
    skipped: Vec<String>,
    stop_seen: Option<Instant>,
    /// Latest log time seen on the tap (ns).
    latest_ns: u64,
}

/// How long a stopping recorder waits for a tap that has not closed its stream.
const TAP_END_WAIT: Duration = Duration::from_secs(3);

impl TapInput {
    fn new(feed: TapFeed, topics: Vec<String>) -> Self {
        TapInput {
            feed,
            ended: false,
            topics,
            skipped: Vec::new(),
            stop_seen: None,
            latest_ns: 0,
        }
    }

    /// Whether the stopping recorder should still wait for the tap's end.
    fn open(&mut self, stopping: bool) -> bool {
        if !stopping || self.ended || !self.feed.connected() {
            return false;
        }
        let since = *self.stop_seen.get_or_insert_with(Instant::now);
        since.elapsed() < TAP_END_WAIT
    }

    /// Writes every sample that has arrived; returns how many.
    fn drain(&mut self, bag: &mut BagWriter) -> Result<usize> {
        let mut n = 0;
        while !self.ended {
            let f = match self.feed.frames.try_recv() {
                Ok(f) => f,
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => {
                    self.ended = true;
                    break;
                }
            };
            if !self.topics.contains(&f.topic) {
                // Not asked for (a topic list without it): skipped, said once per topic.
                if !self.skipped.contains(&f.topic) {
                    tracing::info!(topic = %f.topic, "recording tap: not recording this topic");
                    self.skipped.push(f.topic);
                }
                continue;
            }
            bag.write_with_publish_time(&f.topic, f.log_ns, f.publish_ns, &f.cdr)?;
            self.latest_ns = self.latest_ns.max(f.log_ns);
            n += 1;
        }
        Ok(n)
    }
}

/// A running recorder: a thread draining the subscriptions into the bag.
pub struct Recorder {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<Result<u64>>>,
    /// The bag directory.
    pub dir: PathBuf,
}

impl Recorder {
    /// Starts recording `topics` (all known ones if empty) of `node` into `dir`; with `tap`,
    /// the [`TAPPED`] topics come from the first node that connects to it (a
    /// `hoppy_ros::tap::Tap`) instead of DDS.
    pub fn start(
        mut node: Node,
        dir: PathBuf,
        topics: &[String],
        options: WriterOptions,
        tap: Option<TapFeed>,
    ) -> Result<Recorder> {
        let mut bag = BagWriter::create(&dir, options)
            .with_context(|| format!("creating bag {}", dir.display()))?;
        let names: Vec<String> = if topics.is_empty() {
            KNOWN.iter().map(|(t, _)| t.to_string()).collect()
        } else {
            topics.to_vec()
        };
        let mut taps = Vec::new();
        let mut tapped = Vec::new();
        for t in &names {
            let from_tap = tap.is_some() && TAPPED.contains(&t.as_str());
            if from_tap {
                tapped.push(t.clone());
            }
            taps.extend(open_tap(&mut node, &mut bag, t, from_tap)?);
        }
        let mut tap = tap.map(|feed| TapInput::new(feed, tapped));
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let thread = std::thread::Builder::new()
            .name("hoppy-recorder".into())
            .spawn(move || -> Result<u64> {
                let clock = node.clock();
                let mut total = 0u64;
                let mut last_flush = Instant::now();
                loop {
                    let stopping = flag.load(Ordering::Relaxed);
                    let mut n = 0;
                    // With a tap, the other topics are stamped with the tapped node's latest
                    // time (its /clock), not a clock of our own: reading /clock over DDS would
                    // be another 1 kHz reader.
                    let tap_time = match tap.as_mut() {
                        Some(t) => {
                            n += t.drain(&mut bag)?;
                            Some(t.latest_ns)
                        }
                        None => None,
                    };
                    let now = || tap_time.unwrap_or_else(|| clock.now_nanos().max(0) as u64);
                    for t in taps.iter_mut() {
                        n += t
                            .drain(&mut bag, &now)
                            .with_context(|| format!("recording {}", t.topic()))?;
                    }
                    total += n as u64;
                    if last_flush.elapsed() > Duration::from_secs(1) {
                        // Sparse traffic: commit what there is, so a kill loses little.
                        bag.flush()?;
                        last_flush = Instant::now();
                    }
                    // The tap's last batch comes when its node exits: wait for its end.
                    let tap_open = tap.as_mut().is_some_and(|t| t.open(stopping));
                    if stopping && n == 0 && !tap_open {
                        break;
                    }
                    if n == 0 {
                        // DDS readers keep a few samples each: poll often when the 1 kHz
                        // topics come through them; the tap buffers on its own.
                        std::thread::sleep(if tap.is_some() {
                            Duration::from_millis(2)
                        } else {
                            Duration::from_micros(500)
                        });
                    }
                }
                bag.finish()?;
                drop(node);
                Ok(total)
            })
            .context("starting the recorder thread")?;
        Ok(Recorder {
            stop,
            thread: Some(thread),
            dir,
        })
    }

    /// Drains what is waiting, closes the bag and returns the number of messages recorded.
    pub fn finish(mut self) -> Result<u64> {
        self.stop.store(true, Ordering::Relaxed);
        match self.thread.take() {
            Some(t) => t
                .join()
                .map_err(|_| anyhow::anyhow!("the recorder thread panicked"))?,
            None => Ok(0),
        }
    }
}

/// Writer options from the command-line values.
pub fn writer_options(
    compression: &str,
    max_size: Option<u64>,
    max_duration: Option<f64>,
) -> Result<WriterOptions> {
    let c: Compression = compression
        .parse()
        .map_err(|e| anyhow::anyhow!("--compression: {e}"))?;
    if let Some(d) = max_duration {
        if !(d.is_finite() && d > 0.0) {
            bail!("--max-bag-duration must be positive, got {d}");
        }
    }
    Ok(WriterOptions::new()
        .compression(c)
        .max_file_size(max_size)
        .max_file_duration_ns(max_duration.map(|d| (d * 1e9) as u64)))
}

/// `hoppy record`.
pub fn run(args: RecordArgs) -> Result<()> {
    let options = writer_options(&args.compression, args.max_bag_size, args.max_bag_duration)?;
    if args.all && !args.topics.is_empty() {
        bail!("give either -a/--all or a list of topics, not both");
    }
    let dir = match args.output {
        Some(d) => d,
        None => {
            let secs = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map(|d| d.as_secs())
                .unwrap_or(0);
            PathBuf::from(format!("rosbag2_{secs}"))
        }
    };
    let mut ros_args = vec!["hoppy_record".to_string()];
    if args.use_sim_time {
        ros_args.extend([
            "--ros-args".into(),
            "-p".into(),
            "use_sim_time:=true".into(),
        ]);
    }
    let node = hoppy_ros::NodeBuilder::from_args(ros_args, "hoppy_record")?
        .build()
        .context("starting the recorder node")?;
    let shutdown = node.shutdown();
    let tap_path = args.tap.filter(|p| !p.as_os_str().is_empty());
    let (feed, reader) = match tap_path.as_deref() {
        Some(p) => {
            let mut source = TapSource::listen(p)?;
            let feed = source.lossless_feed();
            (Some(feed), Some(source.start()?))
        }
        None => (None, None),
    };
    let recorder = Recorder::start(node, dir.clone(), &args.topics, options, feed)?;
    if let Some(p) = &tap_path {
        eprintln!(
            "hoppy record: taking {} from the recording tap at {}",
            TAPPED.join(", "),
            p.display()
        );
    }
    eprintln!(
        "hoppy record: recording into {} (Ctrl-C to stop)",
        dir.display()
    );
    let deadline = args
        .duration
        .map(|d| Instant::now() + Duration::from_secs_f64(d));
    while !shutdown.is_requested() {
        if deadline.is_some_and(|d| Instant::now() >= d) {
            break;
        }
        shutdown.wait_timeout(Duration::from_millis(100));
    }
    let n = recorder.finish();
    drop(reader);
    if let Some(p) = &tap_path {
        let _ = std::fs::remove_file(p);
    }
    let n = n?;
    eprintln!("hoppy record: {n} messages in {}", dir.display());
    Ok(())
}
